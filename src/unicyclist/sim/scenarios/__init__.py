"""Named simulation scenarios: the thesis's time responses and a few beyond them.

:mod:`~unicyclist.sim.scenarios.registry` says what a scenario is and builds, runs and
reruns one; each family is one module that registers its scenarios when imported:

* :mod:`~unicyclist.sim.scenarios.thesis`: chapters 3 and 4, the friction cases;
* :mod:`~unicyclist.sim.scenarios.bangbang`: chapter 6, ``fig-6.6.1``;
* :mod:`~unicyclist.sim.scenarios.schedule_ramp`: chapter 5, ``schedule-ramp``;
* :mod:`~unicyclist.sim.scenarios.ride`: ``ride``, any riding controller of
  :mod:`unicyclist.sim.riders` at a commanded wheel speed (what campaigns vary);
* :mod:`~unicyclist.sim.scenarios.robust`: ``robust-ride``, the robust controller of an
  automatic design;
* :mod:`~unicyclist.sim.scenarios.excite`: ``excite``, a ride that excites the modes for
  identification;
* :mod:`~unicyclist.sim.scenarios.hold`: ``station-keeping`` and ``stop-and-hold``, the
  nonlinear MPC at rest; their loop runs in Python (``loop="python"``), sample by sample
  through :mod:`unicyclist.sim.station`, as :mod:`~unicyclist.sim.scenarios.station`
  implements (imported only when one runs);
* :mod:`~unicyclist.sim.scenarios.mission`: ``mission``, the whole ride (hold, start,
  ride, stop, hold) of the mission supervisor, in the compiled engine.

Typical use::

    from unicyclist.sim import scenarios
    result = scenarios.run("fig-4.8.2.5", params, spec, plant="linear")
    result.to_dataframe()
"""

from __future__ import annotations

# isort: off
# each family registers its scenarios on import, in this order (``--list`` shows it)
from unicyclist.sim.scenarios import thesis
from unicyclist.sim.scenarios import bangbang, schedule_ramp
from unicyclist.sim.scenarios import ride, robust
from unicyclist.sim.scenarios import excite
from unicyclist.sim.scenarios import hold
from unicyclist.sim.scenarios import mission

# isort: on
from unicyclist.sim.scenarios.registry import (
    COMMON_SETTINGS,
    DEG,
    LOOPS,
    SCENARIOS,
    Option,
    Scenario,
    ScenarioContext,
    build,
    get,
    names,
    recorded_arguments,
    register,
    rerun,
    run,
)

__all__ = [
    "COMMON_SETTINGS",
    "DEG",
    "LOOPS",
    "SCENARIOS",
    "Option",
    "Scenario",
    "ScenarioContext",
    "bangbang",
    "build",
    "excite",
    "get",
    "hold",
    "mission",
    "names",
    "recorded_arguments",
    "register",
    "rerun",
    "ride",
    "robust",
    "run",
    "schedule_ramp",
    "thesis",
]
