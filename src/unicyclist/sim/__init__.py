"""Sampled-data simulation: plants, friction, sensors, actuators, engine, results, scenarios.

Typical use::

    from unicyclist.sim import scenarios
    result = scenarios.run("fig-4.8.2.5", params, spec, plant="linear")
    result.to_dataframe()
"""

PLANT_KINDS: tuple[str, ...] = ("linear", "thesis", "full")
"""The plant kinds: the linearised model the thesis simulates, the A.12 model nonlinear
in yaw rate, and the fully nonlinear model (:func:`unicyclist.sim.plants.make_plant`)."""
