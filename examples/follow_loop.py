"""The controller in a user's own loop: the paper's robot follows a closed 3-D loop.

Run: ``.venv/bin/python examples/follow_loop.py``. Here the "robot" is pathfollow's nominal
plant; on hardware, read q, q̇ and the base pose from the robot instead.
"""

import numpy as np

from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig, Measurement
from pathfollow.robot import RobotState, paper_robot
from pathfollow.sim import NominalPlant

t = np.linspace(0.0, 2.0 * np.pi, 13)
points = np.c_[1.5 * np.cos(t), np.sin(t), 0.65 + 0.1 * np.sin(2.0 * t)]
points[-1] = points[0]
path = Path.from_waypoints(points, closed=True)

robot = paper_robot()
config = ControllerConfig(
    speed=0.1,
    rho=-10.0,
    weights=[20.0, 20.0, 20.0, 20.0, 0.1, 0.1],
    joint_intervals=[np.radians([80.0, 100.0]), None, None, None],  # waist ahead
)
controller = Controller(robot, path, config)

plant = NominalPlant(robot)
q0 = np.radians([90.0, 45.0, -80.0, 0.0])
x = plant.reset(RobotState(q0, np.zeros(4), np.array([1.75, -0.72, np.pi / 2])))
dt = 1e-3
for k in range(20_000):  # 20 s at 1 kHz
    state = plant.layout.unpack(x)  # X = (q, q̇, base pose, ψ): robot.state_layout
    cmd = controller.step(Measurement(state.q, state.dq, state.base), dt)
    x = plant.advance(dt, cmd.u_m, cmd.gamma_b, cmd.gamma_s)
    if k % 4000 == 0:
        print(f"t = {k * dt:5.1f} s  η1 = {cmd.eta1:6.3f} m  η2 = {cmd.eta2:.4f} m/s  "
              f"|ξ1| = {1e3 * np.linalg.norm(cmd.xi1):8.3f} mm")  # fmt: skip
print(f"after 20 s: |ξ1| = {1e3 * np.linalg.norm(cmd.xi1):.4f} mm, η2 = {cmd.eta2:.5f} m/s")
