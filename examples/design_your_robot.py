"""Design the thesis's controllers for another robot and check that they still work.

Run:  python examples/design_your_robot.py
"""

from unicyclist import analysis, linear, preset
from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.spec import thesis_spec

# A lighter turntable on a longer mast than the thesis's robot.
robot = preset("thesis").replace(m_t=15.0, l_t=1.0)
spec = thesis_spec()

lon = design_longitudinal(robot, spec.longitudinal)
print("pitch modes:", analysis.eigenstructure(lon.plant).values.round(3))
print("LQR gain:", lon.lqr.gain.round(3), "Kalman poles:", lon.kalman.poles.round(3))
print("wheel-speed loop stable:", lon.stable, lon.outer_loop_poles.round(3))

for wheel_speed in (1.0, 2.0, 4.0):
    lat = design_lateral(robot, spec.with_wheel_speed(wheel_speed).lateral)
    tf = analysis.siso_tf(linear.lateral(robot, wheel_speed), "Gamma_t", "psi_dot")
    print(f"Omega_o = {wheel_speed}: psi_dot/Gamma_t = {tf}")
    print("   heading loop stable:", lat.stable, lat.heading_loop_poles.round(3))
