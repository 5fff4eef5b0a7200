"""Runtime controllers: what runs each sample, each step written once.

Every controller is bound to a plant (``controller.bind(plant)``) and gives a compiled
step ``step(t, z, y, r, c, u)`` over flat float64 arrays
(:mod:`~unicyclist.controllers.interface`). The modules:

* :mod:`~unicyclist.controllers.lti`: linear time-invariant compensators (the
  continuous designs of chapters 3 and 4, zero-order-hold discretised);
* :mod:`~unicyclist.controllers.lateral`: the discrete lateral LQG with heading loop,
  fixed or gain-scheduled (chapter 5), and the compiled pieces every lateral controller
  shares;
* :mod:`~unicyclist.controllers.bangbang`: the bang-bang actuator block with online
  friction estimation (chapter 6);
* :mod:`~unicyclist.controllers.reference`: plain-Python references of the shared
  pieces, against which the compiled steps are tested.
* :mod:`~unicyclist.controllers.robust`: the robust riding controller of an automatic
  design (:mod:`unicyclist.design.auto`), gain-scheduled and anti-windup;
* :mod:`~unicyclist.controllers.ekf` and :mod:`~unicyclist.controllers.nmpc`: an extended
  Kalman filter and a nonlinear model-predictive controller on the full model, combined
  into the station keeper of :mod:`~unicyclist.controllers.station`;
* :mod:`~unicyclist.controllers.policy`: the learned station policy, a small network of
  fixed cost per call trained to imitate that station keeper (step ``policy.policy_step``);
* :mod:`~unicyclist.controllers.mission`: the mission supervisor, the station policy and
  the robust riding controller packed into one step that holds, starts, rides, stops and
  holds again (step ``mission.mission_step``).

The compiled steps (numba ``njit`` kernels over flat float64 arrays, each wrapped in a
``cfunc`` of :data:`~unicyclist.controllers.interface.CONTROLLER_SIG` for the engine):

* ``lti.lti_accumulate``, step ``lti.lti_step``: layout in
  :mod:`~unicyclist.controllers.lti`;
* ``lateral.scheduled_lqg_kernel``, step ``lateral.scheduled_lqg_step``: layout in
  :mod:`~unicyclist.controllers.lateral`;
* ``bangbang.bang_bang_kernel``, step ``bangbang.bang_bang_step``: layout in
  :mod:`~unicyclist.controllers.bangbang`.

The lateral kernels share ``lateral.gains_at``, ``measured_wheel_speed``, ``read_lateral``, ``kalman_correct``,
``lqg_command``, ``kalman_predict`` and ``longitudinal_behind`` (which runs
``lti_accumulate``). Nothing is imported here at import time, so that importing one
controller does not compile the others.

Every flat array a compiled step reads (constants, state, working values) is a declared
:class:`unicyclist.layout.Layout` owned by its controller module; :func:`layouts` lists
them all (the tables of ``docs/layouts.md``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from unicyclist.layout import Layout

__all__ = ["layouts"]


def layouts() -> dict[str, Layout]:
    """Every declared layout of the runtime controllers, by name, in reading order.

    Returns
    -------
    dict
        Layout name -> :class:`unicyclist.layout.Layout`: the shared lateral header, gains
        and state (:mod:`~unicyclist.controllers.header`), the scheduled LQG's and the
        bang-bang controller's extensions of them, the LTI compensator's header and the
        robust controller's constants, state and working values, the learned station
        policy's header and state (its network's numbers follow the header in
        :func:`~unicyclist.controllers.policy.network_layout`'s order, sized by the
        network), the mission supervisor's header and state (the packed controllers'
        blocks follow).
    """
    from unicyclist.controllers import bangbang, header, lateral, lti, mission, policy, robust

    found = (
        header.LATERAL_CONSTANTS,
        header.GAIN_LAYOUT,
        header.LATERAL_STATE,
        lateral.CONSTANTS,
        lateral.STATE,
        bangbang.CONSTANTS,
        bangbang.STATE,
        lti.CONSTANTS,
        robust.CONSTANTS,
        robust.STATE,
        robust.WORK,
        policy.CONSTANTS,
        policy.STATE,
        mission.CONSTANTS,
        mission.STATE,
    )
    return {lay.name: lay for lay in found}
