"""Finite-difference checks of the robot's output kinematics: y, ẏ and ÿ = a + B u."""

import numpy as np
import pytest

from robots import along, flow, random_state, robot_on

H = 1e-5


@pytest.mark.parametrize("p", [2, 3])
@pytest.mark.parametrize("kind", ["diff-drive", "omni", "car-like", "fixed"])
def test_a_and_b_match_finite_differences(kind, p):
    robot = robot_on(kind, p)
    rng = np.random.default_rng(11 + p)
    rho = -3.0
    for _ in range(40):
        state, gamma_b = random_state(robot, rng)
        check_output_derivatives(robot, state, gamma_b, rho, rng)


def check_output_derivatives(robot, state, gamma_b, rho, rng):
    """y = output, ẏ and a + B u against finite differences along the exact flow; returns B."""
    y, yd, a, B = robot.kinematics(state, gamma_b, rho)
    np.testing.assert_allclose(y, robot.output(state), atol=1e-12)
    u = rng.normal(size=robot.n_inputs) * 3.0
    rates = flow(robot, state, gamma_b, u, rho)
    fd_y = along(lambda s, g: robot.output(s), state, gamma_b, rates, H)
    np.testing.assert_allclose(yd, fd_y, rtol=1e-7, atol=1e-7)
    fd_yd = along(lambda s, g: robot.kinematics(s, g, rho)[1], state, gamma_b, rates, H)
    np.testing.assert_allclose(a + B @ u, fd_yd, atol=1e-6 * (1.0 + np.abs(fd_yd).max()))
    return B


def test_b_columns_separately():
    """Each input's column of B, by differencing ÿ between inputs."""
    robot = robot_on("car-like")
    rng = np.random.default_rng(5)
    state, gamma_b = random_state(robot, rng)
    rho = -1.0
    _, _, a, B = robot.kinematics(state, gamma_b, rho)
    for k in range(robot.n_inputs):
        u = np.zeros(robot.n_inputs)
        u[k] = 1.0
        rates = flow(robot, state, gamma_b, u, rho)
        fd = along(lambda s, g: robot.kinematics(s, g, rho)[1], state, gamma_b, rates, H)
        np.testing.assert_allclose(a + B[:, k], fd, atol=1e-6 * (1 + np.abs(fd).max()))


def test_steering_cannot_move_the_output_at_rest():
    robot = robot_on("car-like")
    state, _ = random_state(robot, np.random.default_rng(2))
    _, _, _, B = robot.kinematics(state, np.zeros(1), -1.0)
    assert np.abs(B[:, -1]).max() == 0.0


def test_waist_convention_of_the_paper():
    """q1 = 0 points to the vehicle's right, 90° straight ahead, 180° to its left."""
    robot = robot_on("diff-drive")
    for deg, direction in [(0, (0, -1)), (90, (1, 0)), (180, (0, 1))]:
        q = np.radians([deg, 45.0, -80.0, 0.0])
        h = robot.ee_in_base(q) - robot.mount.translation()
        planar = h[:2] / np.linalg.norm(h[:2])
        np.testing.assert_allclose(planar, direction, atol=1e-9)


@pytest.mark.parametrize("axis", ["x", "z"])
@pytest.mark.parametrize("kind", ["diff-drive", "omni", "car-like", "fixed"])
def test_pitch_output_p4_matches_finite_differences(kind, axis):
    """p = 4: the pitch of an end-effector axis over the ground, its rate and ÿ_4 = a_4 + B_4 u."""
    from pathfollow.robot import MobileManipulator

    base_robot = robot_on(kind, 3)
    robot = MobileManipulator(base_robot.arm, base_robot.base, base_robot.mount, 4,
                              pitch_axis=axis)  # fmt: skip
    rng = np.random.default_rng(17)
    rho = -2.0
    for _ in range(30):
        state, gamma_b = random_state(robot, rng)
        if abs(np.cos(robot.output(state)[3])) < 0.2:
            continue  # near a vertical axis the pitch is singular
        B = check_output_derivatives(robot, state, gamma_b, rho, rng)
        assert np.all(B[3, robot.n :] == 0.0)  # the base cannot tilt the tool


def _branched_arm():
    """Three revolute joints, the third on a branch of its own: the frame "tip" rides on the
    second, so the third does not move it."""
    import pinocchio as pin

    from pathfollow.robot.arm import Actuator, Arm

    model = pin.Model()
    inertia = pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.3)
    place = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3]))
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelRY(), place, "j2")
    j3 = model.addJoint(j1, pin.JointModelRX(), place, "j3")
    for j in (j1, j2, j3):
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", j2, pin.SE3(np.eye(3), np.array([0.2, 0.1, 0.4])),
                             pin.FrameType.OP_FRAME))  # fmt: skip
    return Arm(model, "tip", Actuator.torque(np.full(3, 10.0)))


def test_the_steps_tool_terms_are_pinocchios():
    """The compiled step makes the end-effector frame's pose, Jacobian and classical
    acceleration from views of Pinocchio's data (robot.model.tool_terms and tool_jacobian):
    the same as updateFramePlacement's, getFrameJacobian's and getFrameClassicalAcceleration's
    (LOCAL_WORLD_ALIGNED), on each base kind's arm, a URDF arm whose tool sits off its last
    joint, and a frame with a joint off its support (a branch), which moves nothing."""
    import pinocchio as pin

    from pathfollow.robot.arm import Arm, joints_view
    from pathfollow.robot.model import tool_jacobian, tool_terms

    arms = [robot_on(kind).arm for kind in ("diff-drive", "fixed")] + [_branched_arm()]
    arms.append(Arm.from_example_robot_data("panda", "panda_hand_tcp"))
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    rng = np.random.default_rng(3)
    for arm in arms:
        jacobian, jdq = np.zeros((6, arm.n)), np.zeros(6)
        position, rotation = np.zeros(3), np.zeros((3, 3))
        full = arm.model.createData()  # Pinocchio's reference: computeAllTerms' pass
        for _ in range(5):
            q, dq = rng.uniform(-2.0, 2.0, arm.n), rng.normal(size=arm.n)
            arm.law_terms(q, dq)  # (crba and nonLinearEffects)
            tool_terms(arm.tool_frame, position, rotation, jdq)
            tool_jacobian(arm.joint_jacobians, arm.support, position, jacobian)
            pin.computeAllTerms(arm.model, full, q, dq)
            np.testing.assert_array_equal(np.triu(arm.mass), np.triu(full.M))
            np.testing.assert_allclose(arm.nle, full.nle, rtol=0.0, atol=1e-12)
            pose = pin.updateFramePlacement(arm.model, full, arm.frame_id)
            np.testing.assert_allclose(position, pose.translation, rtol=0.0, atol=1e-14)
            np.testing.assert_allclose(rotation, pose.rotation, rtol=0.0, atol=1e-14)
            expected = pin.getFrameJacobian(arm.model, full, arm.frame_id, lwa)
            np.testing.assert_allclose(jacobian, expected, rtol=0.0, atol=1e-14)
            expected = pin.getFrameClassicalAcceleration(arm.model, full, arm.frame_id, lwa)
            np.testing.assert_allclose(jdq, expected.vector, rtol=0.0, atol=1e-12)
            arm.all_terms(q, dq)  # (computeAllTerms, as with obstacles): the same terms
            tool_terms(arm.tool_frame, position, rotation, jdq)
            np.testing.assert_allclose(jdq, expected.vector, rtol=0.0, atol=1e-12)
            np.testing.assert_array_equal(joints_view(arm.data.dJ), joints_view(full.dJ))
    branched = arms[2]
    assert branched.support.tolist() == [1.0, 1.0, 0.0]
    branched.law_terms(np.array([0.3, -0.4, 0.9]), np.zeros(3))
    tool_terms(branched.tool_frame, position, rotation, jdq)
    jacobian = np.zeros((6, 3))
    tool_jacobian(branched.joint_jacobians, branched.support, position, jacobian)
    assert np.abs(jacobian[:, 2]).max() == 0.0 and np.abs(jacobian[:, :2]).max() > 0.1


@pytest.mark.parametrize(
    "arm,frame",
    [("panda", "panda_hand_tcp"), ("tiago_no_hand", "arm_tool_link"), ("ur5", "tool0"),
     ("kinova", "j2s6s200_end_effector")],
)  # fmt: skip
def test_the_arms_reach_bounds_its_tool_at_every_posture(arm, frame):
    """Arm.reach, from which a path no point of which the arm can reach is refused: a bound
    on the tool's distance from the first joint at any posture (TIAGo's first joint is its
    prismatic torso; Kinova's continuous joints turn past ±π), and not a loose one."""
    from pathfollow.robot import make_robot

    a = make_robot(arm=arm, ee_frame=frame, base="fixed").arm
    origin, bound = a.reach()
    rng = np.random.default_rng(5)
    lower = np.where(np.isfinite(a.lower), a.lower, -2.0 * np.pi)
    upper = np.where(np.isfinite(a.upper), a.upper, 2.0 * np.pi)
    farthest = max(float(np.linalg.norm(a.position(rng.uniform(lower, upper)) - origin))
                   for _ in range(2000))  # fmt: skip
    assert farthest <= bound
    assert farthest >= 0.6 * bound, (farthest, bound)
