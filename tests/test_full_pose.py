"""Full-pose outputs: roll/pitch/yaw angles and their representation condition, the orientation
error e = Log(R_dᵀ R) with its exact closed-form error dynamics on 6- and 7-joint arms, units."""
import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mm_casadi as mm
from mm_casadi import so3


def num(x):
    return np.asarray(x, dtype=float)


def _platform():
    P = mm.RobotParameters()
    return mm.UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd), P.g


def ur_like_rows() -> list:
    """A 6-joint industrial arm of UR5-like geometry (standard DH), vendor joint names."""
    d = [0.089, 0, 0, 0.109, 0.095, 0.082]
    a = [0, -0.425, -0.392, 0, 0, 0]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    m = [3.7, 8.4, 2.3, 1.2, 1.2, 0.25]
    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint"]
    return [dict(name=names[i], d=d[i], a=a[i], alpha=alpha[i], mass=m[i], com=(a[i] / 2, 0, 0),
                 inertia=(0.01 * m[i], 0.01 * m[i], 0.008 * m[i]), limits=(-2 * np.pi, 2 * np.pi))
            for i in range(6)]


def iiwa_like_rows() -> list:
    """A 7-joint arm with a spherical shoulder and a spherical wrist (KUKA-iiwa-like DH)."""
    d = [0.36, 0, 0.42, 0, 0.40, 0, 0.126]
    alpha = [-np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2, 0]
    m = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3]
    return [dict(name=f"arm_{i + 1}_joint", d=d[i], alpha=alpha[i], mass=m[i], com=(0, 0, -d[i] / 2),
                 inertia=(0.02 * m[i], 0.02 * m[i], 0.01 * m[i]), limits=(-2.9, 2.9)) for i in range(7)]


def wrist_rows() -> list:
    """Three revolute joints R = Rz(q1) Ry(q2) Rz(q3) (a spherical wrist), a 0.1 m tool."""
    alpha = [-np.pi / 2, np.pi / 2, 0]
    return [dict(name=f"w{i + 1}", alpha=alpha[i], d=0.1 if i == 2 else 0.0, mass=1.0, com=(0, 0, 0.02),
                 inertia=(0.01, 0.012, 0.008)) for i in range(3)]


@pytest.fixture(scope="module")
def wrist_robot():
    platform, g = _platform()
    return mm.build_model("wrist_unicycle", platform, mm.SerialArm.from_dh(wrist_rows(), mount=(0.3, 0, 0.3)), g)


def _pose_spec(representation, extra=()):
    return mm.OutputSpec(f"pose_{representation}", (mm.WorldPoint("tool", axes="XY"),),
                         (mm.PlatformPoint("tool"), mm.ToolOrientation(representation=representation), *extra))


def _Ry(phi):
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _Rz(phi):
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


# --- rotations ------------------------------------------------------------------------------

def test_so3_exp_log_and_quaternions_match_scipy():
    R, r, q = ca.SX.sym("R", 3, 3), ca.SX.sym("r", 3), ca.SX.sym("q", 4)
    log = ca.Function("log", [R], [so3.so3_log(R), so3.so3_log_margin(R), so3.matrix_to_quaternion(R)])
    exp = ca.Function("exp", [r], [so3.so3_exp(r)])
    quat = ca.Function("quat", [q], [so3.quaternion_to_matrix(q), so3.quaternion_log(q)])
    rng = np.random.default_rng(4)
    for angle in (1e-10, 1e-3, 0.3, 2.0, 3.1, np.pi - 1e-6):
        for _ in range(4):
            axis = rng.normal(size=3)
            v = angle * axis / np.linalg.norm(axis)
            Rm = Rotation.from_rotvec(v).as_matrix()
            e, margin, quaternion = (num(x).ravel() for x in log(Rm))
            np.testing.assert_allclose(e, v, atol=1e-12 if angle < 3.1 else 1e-8)
            assert margin[0] == pytest.approx(np.pi - angle, abs=1e-9)
            xyzw = Rotation.from_matrix(Rm).as_quat()
            np.testing.assert_allclose(quaternion, np.sign(xyzw[3]) * np.r_[xyzw[3], xyzw[:3]], atol=1e-12)
            np.testing.assert_allclose(num(exp(v)), Rm, atol=1e-14)
            R_q, r_q = quat(-3.0 * quaternion)  # any scale; r from w > 0 only
            np.testing.assert_allclose(num(R_q), Rm, atol=1e-14)
            np.testing.assert_allclose(num(quat(quaternion)[1]).ravel(), v, atol=1e-12 if angle < 3.1 else 1e-6)
    J = ca.Function("J", [R], [ca.jacobian(so3.so3_log(R), R)])(np.eye(3))  # smooth through the identity
    assert np.all(np.isfinite(num(J)))


# --- angles ----------------------------------------------------------------------------------

def test_rpy_and_tool_angles_are_the_zyx_angles_of_the_frame(wrist_robot):
    robot = wrist_robot
    spec = mm.OutputSpec("angles", (mm.WorldPoint("tool", axes="XY"),), (mm.ToolOrientation(),))
    rpy = mm.output_map(robot, spec)
    single = [mm.output_map(robot, mm.OutputSpec("a", (mm.WorldPoint(axes="XY"),),
                                                 (mm.ToolAngle("roll"), mm.ToolAngle("pitch"), mm.ToolAngle("yaw"))))]
    assert rpy.labels[2:] == ("roll[tool]", "pitch[tool]", "yaw[tool]") and rpy.units == ("m", "m", "rad", "rad", "rad")
    assert rpy.conditions[2].name == "representation" and rpy.conditions[2].unit == "rad"
    rng = np.random.default_rng(0)
    for _ in range(5):
        q_r = rng.uniform(-1.5, 1.5, 3)
        q = np.r_[0.1, -0.2, 0.3, 0, 0, q_r]
        R = (Rotation.from_euler("z", q_r[0]) * Rotation.from_euler("y", q_r[1])
             * Rotation.from_euler("z", q_r[2]))  # the wrist, written independently
        yaw, pitch, roll = R.as_euler("ZYX")
        np.testing.assert_allclose(num(rpy.functions["y"](q)).ravel()[2:], [roll, pitch, yaw], atol=1e-12)
        np.testing.assert_allclose(num(single[0].functions["y"](q)).ravel()[2:], [roll, -pitch, yaw], atol=1e-12)
        margin = float(rpy.functions["conditions"](q, np.zeros(robot.nz))[2])
        assert margin == pytest.approx(np.pi / 2 - abs(pitch), abs=1e-12)


@pytest.mark.slow
def test_rpy_condition_stops_a_run_before_the_angles_become_undefined(wrist_robot):
    robot = wrist_robot
    out = mm.output_map(robot, mm.OutputSpec("rpy", (mm.WorldPoint("tool", axes="XY"),), (mm.ToolOrientation(),)))
    controller = mm.DecouplingController(robot, out, 100, 20)
    q0 = np.r_[0, 0, 0, 0, 0, 0, 0.5, 0]
    x0 = num(out.functions["y"](q0)).ravel()
    # the pitch rises from 0.5 rad at 0.6 rad/s: π/2 (yaw and roll undefined) at t = 1.78 s
    traj = mm.DesiredTrajectory.from_function(lambda t: [x0[0] + 0.2 * t, x0[1], 0, 0.5 + 0.6 * t, 0])
    with pytest.raises(mm.SingularConfigurationError, match="representation") as refused:
        mm.simulate(robot, controller, traj, 3.0, q0, np.zeros(robot.nz), dt=1e-2)
    assert refused.value.unit == "rad" and refused.value.time < (np.pi / 2 - 0.5) / 0.6
    # (chunk: the engine integrates a chunk of samples before it checks the margins; a short one
    # stops before the integrator has to cross the singular pitch itself)
    run = mm.simulate(robot, controller, traj, 3.0, q0, np.zeros(robot.nz), dt=1e-2, preflight=False, chunk=5)
    assert run.event is not None and run.event.condition == "representation"
    assert run.t[-1] < (np.pi / 2 - 0.5) / 0.6 and np.all(np.abs(run.y[:, 3]) < np.pi / 2 - 0.04)


@pytest.mark.slow
def test_orientation_error_tracks_through_an_rpy_singularity(wrist_robot):
    robot = wrist_robot
    out = mm.output_map(robot, mm.OutputSpec("err", (mm.WorldPoint("tool", axes="XY"),),
                                             (mm.ToolOrientation(representation="error"),)))
    assert out.labels[2:] == ("e_x[tool]", "e_y[tool]", "e_z[tool]") and out.units[2:] == ("rad",) * 3
    assert [c.name for c in out.reference_conditions] == ["orientation"]
    controller = mm.DecouplingController(robot, out, 64, 16)
    q0 = np.r_[0, 0, 0, 0, 0, 0.05, 0.5, -0.1]  # 0.1 rad off the desired orientation
    x0 = num(out.functions["y"](q0)).ravel()
    # R_d = Ry(0.5 + 0.6 t): the Z-Y-X pitch passes π/2 at 1.78 s; the wrist stays regular
    traj = mm.DesiredTrajectory.from_function(lambda t: [x0[0] + 0.2 * t, x0[1]],
                                              orientation=lambda t: _Ry(0.5 + 0.6 * t))
    run = mm.simulate(robot, controller, traj, 2.5, q0, np.zeros(robot.nz), dt=1e-2)
    assert run.completed and np.all(run.yd[:, 2:] == 0)
    np.testing.assert_allclose(run.e, run.closed_form(), atol=1e-8)
    assert np.abs(run.e[0, 2:]).max() > 0.05  # a real transient, not a trivial match
    rpy = mm.output_map(robot, mm.OutputSpec("rpy", (mm.WorldPoint("tool", axes="XY"),), (mm.ToolOrientation(),)))
    margins = num(rpy.functions["conditions"].map(run.t.size)(run.q.T, run.z.T))[2]
    assert margins.min() < 0.01  # where the angles of the first choice are undefined
    R_final = num(ca.Function("R", [robot.q], [out.references[0][1]])(run.q[-1]))
    np.testing.assert_allclose(Rotation.from_matrix(R_final).as_rotvec(), [0, 0.5 + 0.6 * 2.5, 0],
                               atol=np.abs(run.e[-1]).max() * 2 + 1e-9)


def test_desired_orientation_as_quaternion_or_matrix_gives_the_same_rows():
    t = ca.SX.sym("t")
    phi = 0.3 + 0.7 * t
    R = ca.mtimes(_Rz(0.2 * t), _Ry(phi))
    w, s = ca.cos(phi / 2), ca.sin(phi / 2)  # the same rotation as the product (z by 0.2 t) ⊗ (y by φ)
    cz, sz = ca.cos(0.1 * t), ca.sin(0.1 * t)
    q = ca.vertcat(cz * w, -sz * s, cz * s, sz * w)
    a = mm.DesiredTrajectory(t, ca.vertcat(t), orientation=R)
    b = mm.DesiredTrajectory(t, ca.vertcat(t), orientation=2 * q, orientation_row=1)
    times = np.linspace(0, 3, 7)
    for x, y in zip(a(times), b(times)):
        np.testing.assert_allclose(x, y, atol=1e-12)
    yd, w_d, w_dot = a(times)
    for k, tk in enumerate(times):  # ω_d in the desired frame's axes, by finite differences
        Rk = lambda s: Rotation.from_euler("z", 0.2 * s) * Rotation.from_euler("y", 0.3 + 0.7 * s)  # noqa: E731
        np.testing.assert_allclose(Rotation.from_rotvec(yd[k, 1:]).as_matrix(), Rk(tk).as_matrix(), atol=1e-12)
        h = 1e-6
        omega = (Rk(tk).inv() * Rk(tk + h)).as_rotvec() / h
        np.testing.assert_allclose(w_d[k, 1:], omega, atol=1e-5)
    with pytest.raises(ValueError, match="rotation matrix or a quaternion"):
        mm.DesiredTrajectory(t, ca.vertcat(t), orientation=ca.vertcat(t, t))


# --- 6- and 7-joint arms: full pose, closed form -----------------------------------------------

def _full_pose_run(robot, out, q_r0, Kp, Kd, t_final, extra=()):
    q0 = np.r_[0, 0, 0, 0, 0, q_r0]
    R0 = num(ca.Function("R", [robot.q], [out.references[0][1]])(q0))
    p0 = num(ca.Function("p", [robot.q], [robot.end_effector_local()])(q0)).ravel()
    xy = num(out.functions["y"](q0)).ravel()[:2]
    traj = mm.DesiredTrajectory.from_function(
        lambda t: [xy[0] + 0.02 + 0.3 * t, xy[1] + 0.05 * ca.sin(t), p0[0] + 0.02 * ca.sin(t), p0[1],
                   p0[2] + 0.03 * ca.sin(2 * t), *[f(t) for f in extra]],
        orientation=lambda t: ca.mtimes([ca.DM(R0), _Rz(0.3 * ca.sin(t)), _Ry(0.2 * t)]), orientation_row=5)
    q0[-3:] += (0.04, -0.03, 0.05)  # start off the desired orientation
    controller = mm.DecouplingController(robot, out, Kp, Kd)
    return mm.simulate(robot, controller, traj, t_final, q0, np.zeros(robot.nz), dt=1e-2, preflight=False)


@pytest.fixture(scope="module")
def ur_robot():
    platform, g = _platform()
    return mm.build_model("ur_like", platform, mm.SerialArm.from_dh(ur_like_rows(), mount=(0.25, 0, 0.3)), g)


@pytest.mark.slow
def test_six_joint_arm_tracks_the_full_pose_with_the_closed_form_errors(ur_robot):
    robot = ur_robot
    out = mm.output_map(robot, _pose_spec("error"))
    assert out.units == ("m",) * 5 + ("rad",) * 3 and out.conditions[1].unit == "m"
    run = _full_pose_run(robot, out, [0.3, -1.2, 1.5, -1.6, -1.5, 0.2], 25, 10, 1.0)
    assert run.completed and run.y_units == out.units and run.u_units == ("N m",) * 8
    np.testing.assert_allclose(run.e, run.closed_form(), atol=1e-8)
    assert np.abs(run.e[0, 5:]).max() > 0.01
    # the arm margin is a length: scaling the 3 angle rows by 2 m multiplies det Φ_r by 2³, the
    # geometric mean over 6 revolute joints by 2^(3/6)
    q = run.q[-1]
    twice = mm.output_map(robot, mm.OutputSpec("pose2", _pose_spec("error").y1, _pose_spec("error").y2, length=2.0))
    ratio = float(twice.functions["conditions"](q, np.zeros(robot.nz))[1] / out.functions["conditions"](q, np.zeros(robot.nz))[1])
    assert ratio == pytest.approx(np.sqrt(2.0), rel=1e-12)


@pytest.mark.slow
def test_seven_joint_arm_pose_plus_a_free_joint_and_the_fixed_elbow_is_structurally_singular():
    platform, g = _platform()
    robot = mm.build_model("iiwa_like", platform, mm.SerialArm.from_dh(iiwa_like_rows(), mount=(0.3, 0, 0.4)), g)
    elbow = mm.output_map(robot, _pose_spec("error", (mm.JointCoordinates(("arm_4_joint",)),)))
    assert elbow.structure.singular  # spherical shoulder and wrist: the pose fixes the elbow flexion
    with pytest.raises(mm.StructurallySingularError):
        mm.DecouplingController(robot, elbow, 25, 10)
    out = mm.output_map(robot, _pose_spec("error", (mm.JointCoordinates(("arm_3_joint",)),)))
    assert not out.structure.singular and out.units[-1] == "rad"
    run = _full_pose_run(robot, out, [0.2, 0.6, 0.1, -1.2, 0.3, 0.8, 0.1], 25, 10, 1.0,
                         extra=(lambda t: 0.1 + 0.2 * ca.sin(t),))
    assert run.completed
    np.testing.assert_allclose(run.e, run.closed_form(), atol=1e-8)


# --- inverse kinematics and the pre-flight for real arms ---------------------------------------

@pytest.mark.slow
def test_preflight_without_joints_finds_a_reachable_pose_and_names_an_unreachable_one(ur_robot, capfd):
    robot = ur_robot
    out = mm.output_map(robot, _pose_spec("rpy"))
    q_r = np.array([0.3, -1.2, 1.5, -1.6, -1.5, 0.2])  # a pose of the arm: its outputs are reachable
    y = num(out.functions["y"](np.r_[0, 0, 0, 0, 0, q_r])).ravel()
    traj = mm.DesiredTrajectory.from_function(lambda t: [*(y[:4] + [0.1 * t, 0, 0.02 * t, 0]), *y[4:]])
    report = mm.regularity.preflight(out, traj, 1.0, dt=0.1)  # no q_r0: several seeds, then tracked
    assert report.reachable.all() and report.regular
    far = mm.DesiredTrajectory.from_function(lambda t: [0.1 * t, 0, 2.0, 0, 0.5, 0, 0.3, 0])
    with pytest.raises(mm.UnreachableTargetError, match="out of reach: the closest the arm gets") as hit:
        mm.regularity.preflight(out, far, 1.0, dt=0.1, raise_on_singular=True)
    assert "x_p = 2 m" in str(hit.value) and "yaw[tool] = 0 rad" in str(hit.value) and hit.value.miss > 0.5
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""  # no solver prints on the terminal


def test_start_on_a_singular_set_of_the_output_choice_is_named_with_sigma_min(wrist_robot):
    out = mm.output_map(wrist_robot, mm.OutputSpec("err", (mm.WorldPoint("tool", axes="XY"),),
                                                   (mm.ToolOrientation(representation="error"),)))
    # R_d = I: every solution has the wrist's middle joint at 0, where its two outer axes align
    with pytest.raises(mm.SingularConfigurationError, match="this output choice is singular here") as hit:
        mm.regularity.arm_start(out, np.zeros(3))
    assert "σ_min of Φ_r = " in str(hit.value) and hit.value.condition == "arm"
    q_r = mm.regularity.arm_start(out, [0, 0.7, 0], near=[0.1, 0.6, 0.0])  # R_d = Ry(0.7)
    np.testing.assert_allclose(q_r, [0, 0.7, 0], atol=1e-8)  # the solution nearest the given joints
    with pytest.raises(mm.InverseKinematicsError, match="did not converge from these 3 seeds"):
        mm.regularity.arm_start(out, [0.4, 2.0, -0.3], seeds=3, max_iter=1)


# --- a vendor-named URDF through the command line ---------------------------------------------

_NAMES7 = ("shoulder_pan_joint", "shoulder_lift_joint", "arm_3_joint", "elbow_joint", "wrist_1_joint",
           "wrist_2_joint", "arm_7_joint")


def seven_joint_urdf() -> str:
    """The iiwa-like arm of :func:`iiwa_like_rows` as a URDF with vendor-style joint names, a
    fixed flange and a tool frame (joint i+1 sits at Tz(d_i) Rx(α_i) in link i's frame)."""
    d = [0.36, 0, 0.42, 0, 0.40, 0, 0.126]
    alpha = [-np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2, 0]
    m = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3]
    links, joints, parent, origin = ['<link name="base_link"/>'], [], "base_link", (0.0, 0.0)
    for i in range(7):
        link = f"link_{i + 1}"
        links.append(f'<link name="{link}"><inertial><origin xyz="0 0 {d[i] / 2:g}"/><mass value="{m[i]:g}"/>'
                     f'<inertia ixx="{0.02 * m[i]:g}" ixy="0" ixz="0" iyy="{0.02 * m[i]:g}" iyz="0" '
                     f'izz="{0.01 * m[i]:g}"/></inertial></link>')
        joints.append(f'<joint name="{_NAMES7[i]}" type="revolute"><parent link="{parent}"/><child link="{link}"/>'
                      f'<origin xyz="0 0 {origin[0]:.17g}" rpy="{origin[1]:.17g} 0 0"/><axis xyz="0 0 1"/>'
                      f'<limit lower="-2.9" upper="2.9" effort="200" velocity="2"/></joint>')
        parent, origin = link, (d[i], alpha[i])
    links.append('<link name="tool0"/>')
    joints.append(f'<joint name="flange" type="fixed"><parent link="link_7"/><child link="tool0"/>'
                  f'<origin xyz="0 0 {d[6]:g}" rpy="0 0 0"/></joint>')
    return '<?xml version="1.0"?>\n<robot name="arm7">\n' + "\n".join(links + joints) + "\n</robot>\n"


@pytest.mark.slow
def test_vendor_joint_names_run_through_the_cli_with_figures_and_angle_units(tmp_path, capsys):
    import json

    from mm_casadi.cli import main

    (tmp_path / "arm7.urdf").write_text(seven_joint_urdf())
    arm = mm.SerialArm.from_urdf(str(tmp_path / "arm7.urdf"), tip_link="tool0", mount=(0.3, 0, 0.4))
    assert arm.joint_names == _NAMES7
    q_r = np.array([0.2, 0.6, 0.1, -1.2, 0.3, 0.8, 0.1])
    sym = ca.SX.sym("q_r", 7)
    origin, chain = arm.frames(sym)["tool"]  # forward kinematics of the arm alone, in the platform frame
    p0, R0 = (num(v) for v in ca.Function("fk", [sym], [origin, mm.rotation_matrix(chain)])(q_r))
    p0 = p0.ravel().tolist()
    x, y, z, w = Rotation.from_matrix(R0).as_quat().tolist()
    c, s = "cos(0.15*sin(t))", "sin(0.15*sin(t))"  # R_d(t) = R(q_r) Rz(0.3 sin t), as a quaternion
    quaternion = [f"{w!r}*{c} - {z!r}*{s}", f"{x!r}*{c} + {y!r}*{s}", f"{y!r}*{c} - {x!r}*{s}", f"{z!r}*{c} + {w!r}*{s}"]
    X0 = 0.3 + p0[0]
    toml = f'''name = "arm7"
[robot]
name = "arm7_unicycle"
[platform]
type = "unicycle"
[arm]
type = "urdf"
file = "arm7.urdf"
tip_link = "tool0"
mount = [0.3, 0, 0.4]
[outputs]
name = "pose"
y1 = [{{ type = "world_point", axes = "XY" }}]
y2 = [{{ type = "platform_point" }}, {{ type = "tool_orientation", representation = "error" }},
      {{ type = "joint_coordinates", names = ["arm_3_joint"] }}]
[controller]
Kp = 25.0
Kd = 10.0
[trajectory]
y = ["{X0!r} + 0.02 + 0.3*t", "{p0[1]!r} + 0.05*sin(t)", "{p0[0]!r}", "{p0[1]!r}", "{p0[2]!r} + 0.03*sin(2*t)",
     "0.1 + 0.05*sin(t)"]
orientation = {json.dumps(quaternion)}
orientation_row = 5
[initial]
pose = [0.3, 0.0, 0.0]
arm_seed = {json.dumps((q_r + 0.05).tolist())}
[run]
t_final = 0.5
dt = 0.01
'''
    (tmp_path / "arm7.toml").write_text(toml)
    assert main(["simulate", "--scenario", str(tmp_path / "arm7.toml"), "--out", str(tmp_path / "run")]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["completed"] and summary["max_deviation_from_closed_form"] < 1e-8
    assert summary["output_units"] == ["m"] * 5 + ["rad"] * 4 and summary["input_units"] == ["N m"] * 9
    units = dict(zip(summary["csv_columns"], summary["csv_units"]))
    assert units["y6"] == units["e8"] == units["yd9"] == "rad" and units["y1"] == "m" and units["wrist_1_joint"] == "rad"
    assert (tmp_path / "run" / "error_y6.png").stat().st_size > 5_000
    err = capsys.readouterr()
    assert "Traceback" not in err.err and "e_x[tool] " in err.out and "rad" in err.out
    from mm_casadi import plots

    result = mm.load_scenario(tmp_path / "arm7.toml").simulate()
    for index, name in ((5, "e_x[tool]"), (8, "arm_3_joint")):
        label = plots.error_figure(result, index).axes[0].get_ylabel()
        assert name in label and label.endswith("rad]")
    assert main(["codegen", "--scenario", str(tmp_path / "arm7.toml"), "--out", str(tmp_path / "c")]) == 0
    header = next((tmp_path / "c").glob("*_api.h")).read_text()
    assert "e_x[tool] [rad]" in header and "wrist_1_joint [rad]" in header and "orientation error" in header


def test_inputs_and_coordinates_carry_their_units_into_errors():
    s = mm.paper_scenario()
    robot = s.robot
    assert robot.u_units == ("N m", "N m", "N m", "N", "N m")  # wheels, θ1, the prismatic θ2, θ3
    assert robot.q_units == ("m", "m", "rad", "rad", "rad", "rad", "m", "rad")
    assert robot.z_units[-3:] == ("rad/s", "m/s", "rad/s") and s.controller.outputs.units == ("m",) * 5
    policy = mm.RegularityPolicy(torque_limits=(1e9, 1e9, 1e9, 1e-3, 1e9))
    law = mm.DecouplingController(robot, s.controller.outputs, 100.0, 100.0, policy=policy)
    with pytest.raises(mm.TorqueLimitError, match=r"\|f_2\| = [0-9.]+ N > 0.001 N") as hit:
        law.torque(s.q0, s.z0, *s.trajectory(0.0))
    assert hit.value.unit == "N"


@pytest.mark.slow
def test_orientation_error_law_in_c_matches_python_and_its_closed_form(wrist_robot, build_dir):
    robot = wrist_robot
    out = mm.output_map(robot, mm.OutputSpec("err", (mm.WorldPoint("tool", axes="XY"),),
                                             (mm.ToolOrientation(representation="error"),)))
    controller = mm.DecouplingController(robot, out, 64, 16)
    q0 = np.r_[0, 0, 0, 0, 0, 0.05, 0.5, -0.1]
    x0 = num(out.functions["y"](q0)).ravel()
    traj = mm.DesiredTrajectory.from_function(lambda t: [x0[0] + 0.2 * t, x0[1]],
                                              orientation=lambda t: _Ry(0.5 + 0.6 * t), name="wrist_desired")
    cc = mm.compile_controller(controller, traj, build_dir=build_dir)
    rng = np.random.default_rng(2)
    for _ in range(5):  # the C law is the Python law, orientation rows (r_d, ω_d, ω̇_d) included
        q = q0 + rng.normal(0, 0.2, robot.nq)
        z, terms = rng.normal(0, 0.5, robot.nz), traj(rng.uniform(0, 2))
        np.testing.assert_allclose(cc.torque(q, z, *terms), num(controller.law(q, z, *terms)).ravel(),
                                   rtol=1e-10, atol=1e-10)
    run = cc.simulate(q0, np.zeros(robot.nz), 2.5, 1e-2, method="dop853", rtol=1e-11, atol=1e-11)
    assert run.completed and np.all(run.yd[:, 2:] == 0)
    np.testing.assert_allclose(run.e, run.closed_form(), atol=1e-8)


def test_any_urdf_name_renders_in_an_error_figure_with_its_unit():
    import io

    from mm_casadi import plots

    t = np.linspace(0, 1, 11)
    names = ("wrist_1_joint", "$odd^name_{x}", "e_x[tool]")
    e = np.outer(np.exp(-t), [0.1, 0.3, 1e-4])
    zeros = np.zeros((t.size, 3))
    result = mm.SimulationResult(t=t, q=zeros, z=zeros, y=e, yd=zeros, e=e, y_dot=-e, yd_dot=zeros, e_dot=-e,
                                 u=zeros, det_Phi_m=np.ones(t.size), det_Phi_r=np.ones(t.size),
                                 q_names=("a", "b", "c"), z_names=("da", "db", "dc"), method="test",
                                 Kp=np.ones(3), Kd=2 * np.ones(3), y_labels=names, y_units=("rad", "m", "rad"))
    for i, name in enumerate(names):
        fig = plots.error_figure(result, i)
        fig.savefig(io.BytesIO(), format="png", dpi=30)  # mathtext would refuse wrist_1_joint in a subscript
        label = fig.axes[0].get_ylabel()
        assert label.endswith(f"{result.y_units[i]}]") and plots.plain_text(name) in label


@pytest.mark.slow
def test_a_figure_failure_keeps_the_csv_and_summary(tmp_path, capsys, monkeypatch):
    from mm_casadi import plots
    from mm_casadi.cli import main

    def broken(*_, **__):
        raise RuntimeError("no display of this kind")

    monkeypatch.setattr(plots, "save_figures", broken)
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "0.5"]) == 4
    assert (tmp_path / "trajectory.csv").stat().st_size > 1000 and (tmp_path / "summary.json").is_file()
    err = capsys.readouterr().err
    assert "the figures failed (RuntimeError: no display of this kind)" in err and "Traceback" not in err


# --- the gallery's URDF robots: full pose -------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("preset, ny", [("six_axis_scenario", 8), ("seven_axis_scenario", 9)])
def test_gallery_urdf_arms_track_their_full_pose_on_the_closed_form(preset, ny):
    """The gallery's 6- and 7-joint URDF arms on the unicycle track the tool position and
    orientation error (plus arm_3_joint on the 7-joint arm), the orientation starting 0.05 rad
    off: ë + K_d ė + K_p e = 0 holds to 1e-8 (measured 4.6e-12 over 0.5 s, RK4 at 2 ms)."""
    pytest.importorskip("yourdfpy")
    from mm_casadi import gallery

    s = getattr(gallery, preset)(t_final=0.5)
    out = s.controller.outputs
    assert out.ny == ny and out.units[5:8] == ("rad",) * 3 and [r for r, _ in out.references] == [5]
    assert out.labels[-1] == ("arm_3_joint" if ny == 9 else "e_z[tool]")
    run = s.run(method="rk4", dt=2e-3)
    assert run.completed and np.abs(run.e[0, 5:8]).max() > 0.03  # the orientation starts off
    np.testing.assert_allclose(run.e, run.closed_form(), atol=1e-8)
