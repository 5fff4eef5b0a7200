"""What runs each sample: runtime controllers (here the nonlinear station-keeping MPC and
its state estimator)."""
