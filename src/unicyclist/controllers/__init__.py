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
"""
