"""URDF import: locked and mimic joints, rigid branches, the whole robot, against Pinocchio and hand sums."""
from importlib import resources

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.bodies import kinetic_energy, potential_energy

pin = pytest.importorskip("pinocchio")

DATA = resources.files("mm_casadi") / "data"
SIX, SEVEN, WHOLE = (str(DATA / f) for f in ("six_axis_arm.urdf", "seven_axis_arm.urdf", "mobile_manipulator.urdf"))
WHEELS = ("wheel_right_joint", "wheel_left_joint")
CASTERS = [f"caster_{s}_{k}_joint" for s in ("front_right", "front_left", "back_right", "back_left") for k in (1, 2)]
WHOLE_LOCKED = {"torso_lift_joint": 0.15, "head_1_joint": 0.0, "head_2_joint": 0.0, "hand_finger_joint1": 0.02}


def arm_M_g(arm, q_r, gravity=9.81):
    """Mass matrix and gravity torques of ``arm`` on a fixed platform, from its bodies' energies."""
    q, qd = ca.SX.sym("q", len(arm.joint_names)), ca.SX.sym("qd", len(arm.joint_names))
    bodies = arm.bodies(q, ca.SX.zeros(3), ())
    T, V = kinetic_energy(bodies, q, qd), potential_energy(bodies, gravity)
    f = ca.Function("Mg", [q, qd], [ca.hessian(T, qd)[0], ca.gradient(V, q)])
    M, g = f(q_r, np.zeros(len(q_r)))
    return np.asarray(M), np.asarray(g).ravel()


def pin_reduced(path, lock: dict, root=None):
    """Pinocchio's model of ``path`` with the joints of ``lock`` (name: value) locked there."""
    model = pin.buildModelFromUrdf(path) if root is None else pin.buildModelFromUrdf(path, root)
    q_ref = pin.neutral(model)
    for name, value in lock.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:  # continuous: (cos, sin)
            q_ref[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            q_ref[joint.idx_q] = value
    reduced = pin.buildReducedModel(model, [model.getJointId(n) for n in lock], q_ref)
    return reduced, reduced.createData()


def pin_M_g(model, data, q):
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T, pin.computeGeneralizedGravity(model, data, q)


@pytest.mark.parametrize("path, tip, lock, pin_lock", [
    # a mimic finger: the test writes its value from the file's multiplier and offset (1, 0)
    (SIX, "tool0", {"finger_left_joint": 0.015}, {"finger_left_joint": 0.015, "finger_right_joint": 0.015}),
    (SEVEN, "hand_tcp", {"hand_finger_joint1": 0.03}, {"hand_finger_joint1": 0.03, "hand_finger_joint2": 0.03}),
    # a joint on the chain locked too: the 7-joint arm becomes a 6-joint one
    (SEVEN, "hand_tcp", {"hand_finger_joint1": 0.01, "arm_3_joint": 0.4},
     {"hand_finger_joint1": 0.01, "hand_finger_joint2": 0.01, "arm_3_joint": 0.4}),
])
def test_locked_arms_equal_pinocchio_reduced_models(path, tip, lock, pin_lock):
    arm = mm.SerialArm.from_urdf(path, tip_link=tip, locked=lock)
    model, data = pin_reduced(path, pin_lock)
    assert model.nq == model.nv == len(arm.joint_names)
    assert tuple(model.names[1:]) == arm.joint_names
    rng = np.random.default_rng(3)
    limits = np.clip(arm.joint_limits, -np.pi, np.pi)
    for _ in range(4):
        q = rng.uniform(limits[:, 0], limits[:, 1])
        M, g = arm_M_g(arm, q)
        M_pin, g_pin = pin_M_g(model, data, q)
        np.testing.assert_allclose(M, M_pin, rtol=0, atol=1e-10 * np.abs(M_pin).max())
        np.testing.assert_allclose(g, g_pin, rtol=0, atol=1e-10 * np.abs(g_pin).max())


def test_locked_arm_frames_equal_pinocchio():
    """The tool frame of a locked arm is Pinocchio's frame placement of the file's TCP link."""
    arm = mm.SerialArm.from_urdf(SEVEN, tip_link="hand_tcp", locked={"hand_finger_joint1": 0.0, "arm_3_joint": -0.2})
    model, data = pin_reduced(SEVEN, {"hand_finger_joint1": 0.0, "hand_finger_joint2": 0.0, "arm_3_joint": -0.2})
    q = np.array([0.3, -0.5, -1.2, 0.4, 1.5, -0.7])
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId("hand_tcp")]
    origin, chain = arm.frames(ca.DM(q))["tool"]
    np.testing.assert_allclose(np.asarray(ca.evalf(origin)).ravel(), placement.translation, atol=1e-12)
    np.testing.assert_allclose(np.asarray(ca.evalf(mm.rotation_matrix(chain))), placement.rotation, atol=1e-12)


def test_mimic_joints_follow_their_master():
    edited = open(SIX).read().replace('<mimic joint="finger_left_joint" multiplier="1.0" offset="0.0"/>',
                                      '<mimic joint="finger_left_joint" multiplier="0.5" offset="0.01"/>')
    tree = mm.UrdfTree(edited, {"finger_left_joint": 0.02})
    assert tree.locked == {"finger_left_joint": 0.02, "finger_right_joint": 0.5 * 0.02 + 0.01}
    with pytest.raises(mm.ModelError, match="'finger_right_joint' mimics 'finger_left_joint' and must be 0.02"):
        mm.UrdfTree(edited, {"finger_left_joint": 0.02, "finger_right_joint": 0.0})
    # the follower's mass sits where its master puts it: the right finger moves 0.02 m along its −y
    # (origin yaw π), i.e. −0.02 m in the gripper's y; the left one +0.02 m: the pair's y centre is 0.
    tree = mm.UrdfTree(SIX, {"finger_left_joint": 0.02})
    body = tree.lumped("gripper_body")
    y = (0.05 * (0.01 + 0.02 + 0.005) + 0.05 * (-0.01 - 0.02 - 0.005)) / 0.55  # fingers; body at y = 0
    assert body.mass == pytest.approx(0.45 + 0.05 + 0.05, abs=1e-15)
    assert body.com[1] == pytest.approx(y, abs=1e-15)


def test_unlocked_branches_and_bad_locks_are_refused_by_name():
    with pytest.raises(mm.ModelError, match=r"'finger_left_joint' \(prismatic\), 'finger_right_joint' \(prismatic, "
                                            r"mimic of 'finger_left_joint'\)\. Lock them with "
                                            r"locked=\{'finger_left_joint': 0\}"):
        mm.SerialArm.from_urdf(SIX, tip_link="tool0")
    with pytest.raises(mm.ModelError, match="'elbow' not found"):
        mm.SerialArm.from_urdf(SIX, tip_link="tool0", locked={"elbow": 0.0})
    with pytest.raises(mm.ModelError, match="'arm_4_joint' = 0.5 is outside its limits"):
        mm.SerialArm.from_urdf(SEVEN, tip_link="hand_tcp", locked={"hand_finger_joint1": 0.0, "arm_4_joint": 0.5})
    with pytest.raises(mm.ModelError, match="'hand_joint' is fixed"):
        mm.SerialArm.from_urdf(SEVEN, tip_link="hand_tcp", locked={"hand_joint": 0.0})


def test_actuator_limits_come_from_the_files_effort():
    arm = mm.SerialArm.from_urdf(SIX, tip_link="tool0", locked={"finger_left_joint": 0.0})
    np.testing.assert_array_equal(arm.effort_limits, [150, 150, 150, 28, 28, 28])
    np.testing.assert_array_equal(arm.velocity_limits, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
    part = mm.urdf_robot.platform_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp", locked=WHOLE_LOCKED)
    assert part.platform.effort_limits == (12.0, 12.0) and part.platform.velocity_limits == (10.15, 10.15)


# --- the whole robot -----------------------------------------------------------------------------

def test_merged_platform_body_equals_the_sums_of_its_links():
    """Mass, mass centre and vertical inertia of everything rigid on the base, summed by hand from
    the file's numbers (base_footprint frame: base_link at z 0.0985; the axle at x = 0)."""
    part = mm.urdf_robot.platform_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp", locked=WHOLE_LOCKED)
    # (mass, com x, com y, izz about the link's own com in base axes)
    caster = lambda x, y: [(0.051, x - 0.006, y, 1.1e-05), (0.088, x - 0.016, y, 1.5e-05)]  # noqa: E731
    links = [(28.26649, -0.0262, 0.0, 0.550939703), (0.5, 0.0, 0.0, 0.0175), (0.16, 0.202, 0.0, 4.0e-05),
             *caster(0.1695, -0.102), *caster(0.1695, 0.102), *caster(-0.1735, -0.102), *caster(-0.1735, 0.102),
             (14.0, -0.062 - 0.0102, 0.0, 0.0681),            # torso_fixed_link
             (6.1, -0.062 + 0.0438, 0.0, 0.0397),             # torso_lift_link
             (0.622, -0.062 + 0.182 - 0.0051, 0.0, 0.00089),  # head_1_link
             (0.666, -0.062 + 0.182 + 0.005 + 0.0512, 0.0, 0.0029),  # head_2_link (rolled π/2: its iyy)
             (0.1, -0.062 + 0.182 + 0.005 + 0.107, 0.0, 1.0e-05)]    # head_camera_link
    m = np.array([link[0] for link in links])
    x, y, izz = (np.array([link[k] for link in links]) for k in (1, 2, 3))
    mass = m.sum()
    cx = (m * x).sum() / mass
    I_p = (izz + m * ((x - cx) ** 2 + y ** 2)).sum()
    platform = part.platform
    assert platform.m_p == pytest.approx(mass, rel=1e-14)
    assert platform.d == pytest.approx(cx, abs=1e-14)  # the axle is at x = 0
    assert platform.I_p == pytest.approx(I_p, rel=1e-12)
    assert (platform.b, platform.r, platform.m_w) == (0.2022, 0.0985, 1.82)
    assert (platform.I_w, platform.I_wd) == (0.008829, 0.004657)
    assert platform.wheel_signs == (1.0, -1.0)  # the left wheel's axis is mirrored in the file
    assert part.caster_joints == tuple(CASTERS)
    # neglected: swivel = caster_1 about its axis + caster_2 (parallel axis); spin = caster_2's izz
    swivel = 1.1e-05 + 0.051 * 0.006**2 + 1.5e-05 + 0.088 * 0.016**2
    assert part.neglected["caster_front_left_1_joint"] == pytest.approx(swivel, rel=1e-12)
    assert part.neglected["caster_front_left_2_joint"] == pytest.approx(2.75e-05, rel=1e-12)


@pytest.mark.parametrize("edit, match", [
    (('<joint name="wheel_right_joint" type="continuous">', '<joint name="wheel_right_joint" type="revolute">'),
     "wheel joint 'wheel_right_joint' is revolute, not a continuous joint"),
    (('<origin xyz="0 -0.2022 0" rpy="-1.570796327 0 0"/>', '<origin xyz="0.05 -0.2022 0" rpy="-1.570796327 0 0"/>'),
     "'wheel_right_joint' at .* and 'wheel_left_joint' at .* are not on one axis"),
    (('<origin xyz="0 -0.2022 0" rpy="-1.570796327 0 0"/>', '<origin xyz="0 -0.2022 0" rpy="-1.570796327 0 0.3"/>'),
     "wheel joint 'wheel_right_joint' turns about .* not about its y axis"),
    (('<cylinder radius="0.0985" length="0.040"/>', '<box size="0.2 0.2 0.04"/>'), "pass r="),
])
def test_bad_wheel_declarations_are_refused_by_name(edit, match):
    text = open(WHOLE).read()
    assert edit[0] in text
    with pytest.raises(mm.ModelError, match=match):
        mm.urdf_robot.platform_from_urdf(text.replace(*edit, 1), wheels=WHEELS, tip_link="hand_tcp", locked=WHOLE_LOCKED)


def test_wheels_are_declared_right_then_left_and_the_class_is_known():
    with pytest.raises(mm.ModelError, match=r"must be \(right, left\)"):
        mm.urdf_robot.platform_from_urdf(WHOLE, wheels=WHEELS[::-1], tip_link="hand_tcp", locked=WHOLE_LOCKED)
    with pytest.raises(mm.ModelError, match="platform 'mecanum' is not supported from a URDF"):
        mm.urdf_robot.platform_from_urdf(WHOLE, platform="mecanum", wheels=WHEELS, tip_link="hand_tcp")
    with pytest.raises(mm.ModelError, match=r"'omni' needs wheels=\(wheel 1, wheel 2, wheel 3\)"):
        mm.urdf_robot.platform_from_urdf(WHOLE, platform="omni", wheels=WHEELS, tip_link="hand_tcp")
    with pytest.raises(mm.ModelError, match="'head_1_joint' \\(revolute\\), 'head_2_joint'"):
        mm.urdf_robot.platform_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp", locked={"torso_lift_joint": 0.1,
                                                                                 "hand_finger_joint1": 0.0})
    with pytest.raises(mm.ModelError, match="off the centre line"):  # the head turned aside
        mm.urdf_robot.platform_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp",
                              locked={**WHOLE_LOCKED, "head_1_joint": 1.3, "head_2_joint": -1.0})


def _one_joint_arm_lock():
    """Everything but arm_1_joint locked: a whole robot that builds in a fraction of a second."""
    return {**WHOLE_LOCKED, **{f"arm_{k}_joint": 0.0 for k in (2, 3, 5, 6, 7)}, "arm_4_joint": -1.0}


def test_a_wheel_inertia_not_symmetric_about_its_axis_is_refused_by_name():
    text = open(WHOLE).read().replace(
        '<inertia ixx="0.004657" ixy="0" ixz="0" iyy="0.004657" iyz="0" izz="0.008829"/>',
        '<inertia ixx="0.005657" ixy="0" ixz="0" iyy="0.004657" iyz="0" izz="0.008829"/>', 1)  # the right wheel
    with pytest.raises(mm.ModelError, match="inertia of wheel 'wheel_right_joint' is not symmetric about its spin"):
        mm.robot_from_urdf(text, wheels=WHEELS, tip_link="hand_tcp", locked=_one_joint_arm_lock())


def test_mirrored_wheel_takes_the_torque_on_its_joint_as_declared():
    """With the left wheel's axis mirrored, +τ on both joints spins the robot (left wheel backwards),
    +τ_R with −τ_L drives it forward: u is the torque on each joint as the file declares it."""
    robot = mm.robot_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp", locked=_one_joint_arm_lock())
    q, z = np.zeros(robot.nq), np.zeros(robot.nz)
    forward = lambda u: np.asarray(robot.dynamics.forward(q, z, u)[1]).ravel()  # noqa: E731
    turn, drive = forward([1.0, 1.0, 0.0]), forward([1.0, -1.0, 0.0])
    b = robot.platform.b
    assert (turn[0] - turn[1]) / b > 0 and abs(turn[0] + turn[1]) < 1e-2 * abs(turn[0] - turn[1])
    assert drive[0] + drive[1] > 0 and abs(drive[0] - drive[1]) < 1e-2 * abs(drive[0] + drive[1])


@pytest.fixture(scope="module")
def whole_robot():
    return mm.robot_from_urdf(WHOLE, wheels=WHEELS, tip_link="hand_tcp", locked=WHOLE_LOCKED)


@pytest.mark.slow
def test_whole_robot_equals_a_planar_pinocchio_tree_reduced_by_hand(whole_robot):
    """Q* and D* of the whole robot = G_fᵀ M G_f and G_fᵀ g of Pinocchio's tree (planar root joint at
    base_footprint, the two wheels, the arm; casters, torso, head and fingers locked), with G_f
    written here from rolling without slip about the file's wheel axes."""
    robot = whole_robot
    lock = {**{c: 0.0 for c in CASTERS}, **WHOLE_LOCKED, "hand_finger_joint2": WHOLE_LOCKED["hand_finger_joint1"]}
    model, data = pin_reduced(WHOLE, lock, pin.JointModelPlanar())
    names = list(model.names)
    b, r, d = 0.2022, 0.0985, robot.platform.d  # the file's half track and radius; d checked above
    axis = {"wheel_right_joint": 1.0, "wheel_left_joint": -1.0}  # y component of each wheel's axis
    rng = np.random.default_rng(5)
    arm = names.index("arm_1_joint")
    for _ in range(3):
        q = np.r_[rng.normal(size=2), rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1, 1, 7) * 0.8]
        q[8] = -1.5  # arm_4_joint within its limits
        x, y, theta = q[:3]
        q_pin = pin.neutral(model)
        q_pin[:4] = x - d * np.cos(theta), y - d * np.sin(theta), np.cos(theta), np.sin(theta)
        for k, wheel in enumerate(WHEELS):
            j = model.joints[names.index(wheel)]
            q_pin[j.idx_q:j.idx_q + 2] = np.cos(q[3 + k]), np.sin(q[3 + k])
        for k in range(7):
            q_pin[model.joints[arm + k].idx_q] = q[5 + k]
        G = np.zeros((model.nv, robot.nz))
        G[0, :2] = 1.0                 # forward speed of the axle midpoint (base_footprint's origin)
        G[2, :2] = 1 / b, -1 / b       # yaw rate
        for wheel, rim in zip(WHEELS, ([2.0, 0.0], [0.0, 2.0])):  # wheel centres' speeds v ± ω b
            G[model.joints[names.index(wheel)].idx_v, :2] = np.array(rim) / (axis[wheel] * r)  # φ̇ a_y r = speed
        for k in range(7):
            G[model.joints[arm + k].idx_v, 2 + k] = 1.0
        M_pin, g_pin = pin_M_g(model, data, q_pin)
        Q = np.asarray(robot.dynamics.Q_star(q))
        D = np.asarray(robot.dynamics.D_star(q)).ravel()
        np.testing.assert_allclose(Q, G.T @ M_pin @ G, rtol=0, atol=1e-10 * np.abs(Q).max())
        np.testing.assert_allclose(D, G.T @ g_pin, rtol=0, atol=1e-10 * np.abs(D).max())
        # u acts on the file's joints: the wheel torques on the wheel joints' velocities as declared
        S = np.zeros((model.nv, robot.nz))
        for k, joint in enumerate([*WHEELS, *(f"arm_{i}_joint" for i in range(1, 8))]):
            S[model.joints[names.index(joint)].idx_v, k] = 1.0
        np.testing.assert_allclose(np.asarray(robot.dynamics.B_star(q)), G.T @ S, rtol=0, atol=1e-12)
    # the translational mass of the whole model equals every link's mass
    total = sum(inertia.mass for inertia in pin.buildModelFromUrdf(WHOLE, pin.JointModelPlanar()).inertias)
    M = np.asarray(robot.dynamics.M(np.r_[0, 0, 0.3, 0, 0, np.zeros(7)]))
    assert M[0, 0] == pytest.approx(total, rel=1e-12)


EXAMPLE = str(resources.files("mm_casadi").parent / "examples" / "mobile_manipulator.toml")


@pytest.mark.slow
def test_whole_robot_end_to_end_from_a_scenario_file(tmp_path):
    """[robot] urdf = … through the CLI, then compile_controller and the C API: the
    compiled law through ctypes equals the CasADi law at the start and along the run."""
    import ctypes
    import json

    from mm_casadi.cli import main
    from mm_casadi.scenario_file import load_scenario

    out = tmp_path / "run"
    assert main(["simulate", "--scenario", EXAMPLE, "--out", str(out), "--t-final", "0.2"]) == 0  # with figures
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True
    assert summary["max_deviation_from_closed_form"] < 1e-8  # RK4 at 2 ms on the critically damped errors
    assert any(p.suffix == ".png" for p in out.iterdir())
    scenario = load_scenario(EXAMPLE).scenario
    robot, controller = scenario.robot, scenario.controller
    # the full pose: the file's task is the Python preset's (its numbers written to 6 and 12 digits)
    assert controller.outputs.labels[5:] == ("e_x[tool]", "e_y[tool]", "e_z[tool]", "arm_3_joint")
    preset = mm.gallery.mobile_manipulator_scenario()
    for t in (0.0, 0.37, 1.0):
        for mine, theirs in zip(scenario.trajectory(t), preset.trajectory(t)):
            np.testing.assert_allclose(mine, theirs, atol=2e-6)
    assert robot.nq == 12 and controller.policy.torque_limits == (12.0, 12.0, 87, 87, 87, 87, 12, 12, 12)
    compiled = mm.compile_controller(controller, scenario.trajectory, build_dir=tmp_path / "build")
    f, dp = compiled.library.functions, ctypes.POINTER(ctypes.c_double)
    rows = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=1, max_rows=60)
    for t in (0.0, 0.1):
        k = int(round(t / 0.002))
        q, z = (scenario.q0, scenario.z0) if t == 0 else (rows[k, 1:13], rows[k, 13:22])
        yd = [np.ascontiguousarray(v) for v in scenario.trajectory(t)]
        expected = np.asarray(controller.law(q, z, *yd)).ravel()
        u = np.zeros(robot.nz)
        args = [np.ascontiguousarray(q), np.ascontiguousarray(z), *yd]
        status = f["control"](*(a.ctypes.data_as(dp) for a in args), compiled.p.ctypes.data_as(dp),
                              u.ctypes.data_as(dp), None)
        assert status == 0
        np.testing.assert_allclose(u, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
