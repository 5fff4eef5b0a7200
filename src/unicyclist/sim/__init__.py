"""Sampled-data simulation: plants, friction, sensors, actuators, controllers, scenarios.

Typical use::

    from unicyclist.sim import scenarios
    result = scenarios.run("fig-4.8.2.5", params, spec, plant="linear")
    result.to_dataframe()
"""
