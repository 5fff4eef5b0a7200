"""Grey-box identification of a robot's parameters and yaw friction from sensor logs.

- :mod:`~unicyclist.studies.identify.logs`: reading and checking logs (CSV: ``time``, the
  motor torques ``Gamma_w``, ``Gamma_t``, any subset of the ``*_meas`` sensor columns);
- :mod:`~unicyclist.studies.identify.predictor`: the one-step-ahead predictor, an extended
  Kalman filter on the project's nonlinear model with the yaw friction's modes;
- :mod:`~unicyclist.studies.identify.fit`: the prediction-error fit, identifiability
  (Jacobian SVD), standard errors, intervals, friction, the fitted parameter file;
- :mod:`~unicyclist.studies.identify.report`: the report page and its figures.
"""

from unicyclist.studies.identify.fit import Identification, identify
from unicyclist.studies.identify.logs import Log, read_log

__all__ = ["Identification", "Log", "identify", "read_log"]
