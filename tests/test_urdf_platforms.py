"""Platform classes other than the unicycle from a vendor-style URDF: omni (3, 0) and car-like (1, 1),
against hand sums and the rolling constraints written from the file's geometry."""
import numpy as np
import pytest

import mm_casadi as mm

pytest.importorskip("yourdfpy")

OMNI_WHEELS = ("wheel_1_joint", "wheel_2_joint", "wheel_3_joint")
#: The omni base's wheels: 0.18 m from the centre at 30°, 150°, 270° (the class's 90°, 210°, 330°
#: turned by ψ = −60°), axle height 0.05 m, radius 0.05 m, each axis pointing inwards.
OMNI_ANGLES, OMNI_RW, OMNI_R = np.radians([30.0, 150.0, 270.0]), 0.18, 0.05


def _link(name, mass, xyz=(0, 0, 0), inertia=(0, 0, 0), geometry=""):
    ixx, iyy, izz = inertia
    return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass}"/>\n      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>\n'
            f'    </inertial>\n{geometry}  </link>\n')


def _joint(name, kind, parent, child, xyz, rpy=(0, 0, 0), axis="0 0 1", limit=""):
    return (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>\n'
            f'    <axis xyz="{axis}"/>\n{limit}  </joint>\n')


def _wheel_geometry(radius):
    shape = f'<cylinder radius="{radius}" length="0.03"/>'
    return (f'    <visual>\n      <origin xyz="0 0 0" rpy="0 1.5707963 0"/>\n      <geometry><mesh filename="package://omni_description/meshes/wheel.dae"/></geometry>\n'
            f'    </visual>\n    <collision>\n      <origin xyz="0 0 0" rpy="0 1.5707963 0"/>\n      <geometry>{shape}</geometry>\n'
            '    </collision>\n')


def _two_joint_arm(parent):
    """A shoulder pan and an elbow on ``parent``'s ``arm_mount`` (0.25 m above the floor)."""
    effort = '    <limit lower="-2.9" upper="2.9" effort="{}" velocity="2.0"/>\n'
    return (_link("upper_arm", 1.5, (0.15, 0, 0), (0.001, 0.012, 0.012)) + _link("forearm", 0.8, (0.1, 0, 0), (0.001, 0.003, 0.003))
            + _link("tool0", 0.0)
            + _joint("shoulder_pan_joint", "revolute", parent, "upper_arm", (0, 0, 0.04), limit=effort.format(40))
            + _joint("elbow_joint", "revolute", "upper_arm", "forearm", (0.3, 0, 0), axis="0 1 0", limit=effort.format(20))
            + _joint("tool_joint", "fixed", "forearm", "tool0", (0.2, 0, 0)))


def omni_urdf() -> str:
    """A vendor-style omnidirectional base (three Swedish wheels, a battery and a counterweight,
    a lidar, the arm mount), with a two-joint arm; ``package://`` meshes and a ``<gazebo>`` block."""
    wheels = ""
    for k, angle in enumerate(OMNI_ANGLES, start=1):
        xyz = (float(round(OMNI_RW * np.cos(angle), 12)), float(round(OMNI_RW * np.sin(angle), 12)), 0.05)
        wheels += _link(f"wheel_{k}_link", 0.4, inertia=(0.0005, 0.0003, 0.0003), geometry=_wheel_geometry(OMNI_R))
        wheels += _joint(f"wheel_{k}_joint", "continuous", "base_link", f"wheel_{k}_link", xyz, (0, 0, float(angle + np.pi)),
                         axis="1 0 0", limit='    <limit effort="8" velocity="30"/>\n')
    return ('<?xml version="1.0"?>\n<robot name="omni_manipulator">\n'
            + _link("base_footprint", 0.0)
            + _link("base_link", 12.0, (0, 0, 0.1), (0.2, 0.2, 0.3))
            + _joint("base_footprint_joint", "fixed", "base_footprint", "base_link", (0, 0, 0))
            + _link("battery_link", 2.0, inertia=(0.002, 0.004, 0.005))
            + _joint("battery_joint", "fixed", "base_link", "battery_link", (0.06, 0, 0.08))
            + _link("counterweight_link", 4.0, inertia=(0.003, 0.003, 0.003))
            + _joint("counterweight_joint", "fixed", "base_link", "counterweight_link", (-0.03, 0, 0.08))
            + _link("lidar_link", 0.5, (0, 0, 0.02), (0.0004, 0.0004, 0.0006))
            + _joint("lidar_joint", "fixed", "base_link", "lidar_link", (0, 0, 0.3))
            + _link("arm_mount", 1.0, (0, 0, 0.02), (0.002, 0.002, 0.003))
            + _joint("arm_mount_joint", "fixed", "base_link", "arm_mount", (0, 0, 0.25))
            + wheels + _two_joint_arm("arm_mount")
            + '  <gazebo reference="base_link"><material>Gazebo/Grey</material></gazebo>\n</robot>\n')


def _rz(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_omni_base_from_its_urdf_equals_the_sums_written_here():
    part = mm.urdf_robot.platform_from_urdf(omni_urdf(), platform="omni", wheels=OMNI_WHEELS, tip_link="tool0")
    p = part.platform
    assert isinstance(p, mm.OmniPlatform)
    # chassis 12 kg at (0, 0, 0.1), battery 2 kg at (0.06, 0, 0.08), counterweight 4 kg at (−0.03, 0, 0.08),
    # lidar 0.5 kg at (0, 0, 0.32), arm mount 1 kg at (0, 0, 0.27): the mass centre on the wheels' centre
    assert p.m_p == pytest.approx(19.5, rel=1e-14)
    I_p = 0.3 + 0.005 + 2.0 * 0.06**2 + 0.003 + 4.0 * 0.03**2 + 0.0006 + 0.003  # izz + m (x² + y²)
    assert p.I_p == pytest.approx(I_p, rel=1e-12)
    assert (p.R_w, p.r, p.m_w, p.I_w, p.I_wd) == pytest.approx((OMNI_RW, OMNI_R, 0.4, 0.0005, 0.0003), rel=1e-12)
    assert p.effort_limits == (8.0, 8.0, 8.0) and p.velocity_limits == (30.0, 30.0, 30.0)
    # the platform frame: at the wheels' centre at axle height, turned by ψ = −60° from base_link
    np.testing.assert_allclose(part.mount_xyz, [0, 0, 0.25 - 0.05], atol=1e-15)
    np.testing.assert_allclose(part.mount_R, _rz(np.radians(60.0)), atol=1e-15)


def test_omni_robot_rolls_as_its_files_wheels_do():
    """q̇ = G η on the wheel rows equals the rim speeds written from the file's wheel positions and
    axes: a wheel spinning at φ̇ about its axis a (contact at rest) moves its centre at r φ̇ (a × e_z)."""
    robot = mm.robot_from_urdf(omni_urdf(), platform="omni", wheels=OMNI_WHEELS, tip_link="tool0")
    assert robot.u_names == ("tau_1", "tau_2", "tau_3", "tau_shoulder_pan_joint", "tau_elbow_joint")
    np.testing.assert_allclose(robot.actuator_limits, [8, 8, 8, 40, 20])
    rng = np.random.default_rng(3)
    psi = np.radians(-60.0)
    for _ in range(3):
        q, eta = rng.uniform(-1, 1, robot.nq), rng.normal(size=robot.nz)
        qdot = np.asarray(robot.dynamics.G(q)).dot(eta)
        v_base = _rz(psi) @ np.r_[eta[0], eta[1], 0.0]  # the platform's twist in base_link's axes
        for k, angle in enumerate(OMNI_ANGLES):
            p = OMNI_RW * np.array([np.cos(angle), np.sin(angle), 0.0])
            axis = -p / OMNI_RW  # the file's axis "1 0 0" after rpy (0, 0, angle + π): inwards
            centre = v_base + np.cross([0, 0, eta[2]], p)
            assert qdot[3 + k] == pytest.approx(centre @ np.cross(axis, [0, 0, 1.0]) / OMNI_R, rel=1e-10)  # the file: 12 digits


def test_omni_robot_model_equals_one_built_from_the_hand_parameters():
    robot = mm.robot_from_urdf(omni_urdf(), platform="omni", wheels=OMNI_WHEELS, tip_link="tool0")
    text = omni_urdf()
    arm = mm.SerialArm.from_urdf(text, base_link="arm_mount", tip_link="tool0", mount=(0, 0, 0.2),
                                 mount_rpy=(0, 0, np.pi / 3))
    # the arm read from arm_mount carries that link (1 kg, izz 0.003): the platform here is the rest
    platform = mm.OmniPlatform(R_w=OMNI_RW, r=OMNI_R, m_p=18.5, I_p=0.3 + 0.005 + 0.0072 + 0.003 + 0.0036 + 0.0006,
                               m_w=0.4, I_w=0.0005, I_wd=0.0003)
    by_hand = mm.build_model("omni_by_hand", platform, arm, 9.81)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, z = rng.uniform(-1, 1, robot.nq), rng.normal(size=robot.nz)
        for name in ("M", "Q_star", "B_star"):
            np.testing.assert_allclose(np.asarray(getattr(robot.dynamics, name)(q)),
                                       np.asarray(getattr(by_hand.dynamics, name)(q)), atol=1e-12)
        np.testing.assert_allclose(np.asarray(robot.dynamics.C_star(q, z)), np.asarray(by_hand.dynamics.C_star(q, z)),
                                   atol=1e-12)


@pytest.mark.parametrize("edit, match", [
    (('name="wheel_2_joint" type="continuous"', 'name="wheel_2_joint" type="revolute"'),
     "wheel joint 'wheel_2_joint' is revolute, not a continuous joint"),
    (('<axis xyz="1 0 0"/>', '<axis xyz="-1 0 0"/>'), "omni wheel joint 'wheel_1_joint' turns about .* not about its inward"),
    (('-0.155884572681 0.09 ', '-0.155884572681 0.1 '), "omni wheel 'wheel_2_joint' is at .* on one circle"),
    (('<origin xyz="0.06 0 0.08"', '<origin xyz="0.06 0.05 0.08"'), r"mass centre is \[.*\] m off the centre of the omni"),
    (('<inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>',
      '<inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>'),
     "inertia of omni wheel 'wheel_1_joint' is not symmetric about its spin axis"),
])
def test_bad_omni_declarations_are_refused_naming_the_joint(edit, match):
    text = omni_urdf()
    assert edit[0] in text, edit[0]
    with pytest.raises(mm.ModelError, match=match):
        mm.urdf_robot.platform_from_urdf(text.replace(*edit, 1), platform="omni", wheels=OMNI_WHEELS, tip_link="tool0")
    with pytest.raises(mm.ModelError, match=r"needs wheels=\(wheel 1, wheel 2, wheel 3\)"):
        mm.urdf_robot.platform_from_urdf(text, platform="omni", wheels=OMNI_WHEELS[:2], tip_link="tool0")


# --- car-like (1, 1) ----------------------------------------------------------------------------

CAR_WHEELS = ("rear_right_wheel_joint", "rear_left_wheel_joint", "front_right_wheel_joint", "front_left_wheel_joint")
CAR_STEERING = ("front_right_steering_joint", "front_left_steering_joint")
#: Wheelbase 0.5 m, half tracks 0.2 (rear) and 0.21 m (front), radii 0.08 and 0.07 m, steering stops ±0.7 rad.
CAR_L, CAR_B, CAR_BF, CAR_R, CAR_RF, CAR_STOP = 0.5, 0.2, 0.21, 0.08, 0.07, 0.7


def car_urdf() -> str:
    """A vendor-style car-like base: rear wheels on the chassis, front wheels on steering knuckles
    (revolute about the vertical through each wheel centre, ±0.7 rad), a sensor mast, an arm mount
    0.3 m ahead of the rear axle, the two-joint arm; meshes by ``package://``."""
    steer = f'    <limit lower="-{CAR_STOP}" upper="{CAR_STOP}" effort="5" velocity="2"/>\n'
    spin = '    <limit effort="{}" velocity="40"/>\n'
    text = ('<?xml version="1.0"?>\n<robot name="car_manipulator">\n'
            + _link("base_link", 20.0, (0.25, 0, 0.15), (0.3, 0.5, 0.8))
            + _link("mast_link", 1.0, (0, 0, 0.1), (0.004, 0.004, 0.001))
            + _joint("mast_joint", "fixed", "base_link", "mast_link", (0.4, 0, 0.3))
            + _link("arm_mount", 0.5, inertia=(0.001, 0.001, 0.001))
            + _joint("arm_mount_joint", "fixed", "base_link", "arm_mount", (0.3, 0, 0.25)))
    for side, y in (("right", -CAR_B), ("left", CAR_B)):
        text += _link(f"rear_{side}_wheel", 1.0, inertia=(0.0016, 0.0032, 0.0016), geometry=_wheel_geometry(CAR_R))
        text += _joint(f"rear_{side}_wheel_joint", "continuous", "base_link", f"rear_{side}_wheel", (0.0, y, CAR_R),
                       axis="0 1 0", limit=spin.format(10))
    for side, y in (("right", -CAR_BF), ("left", CAR_BF)):
        text += _link(f"front_{side}_knuckle", 0.3, inertia=(0.001, 0.001, 0.0015))
        text += _joint(f"front_{side}_steering_joint", "revolute", "base_link", f"front_{side}_knuckle",
                       (CAR_L, y, CAR_R), axis="0 0 1", limit=steer)
        text += _link(f"front_{side}_wheel", 0.8, inertia=(0.0013, 0.0026, 0.0013), geometry=_wheel_geometry(CAR_RF))
        text += _joint(f"front_{side}_wheel_joint", "continuous", f"front_{side}_knuckle", f"front_{side}_wheel",
                       (0.0, 0.0, CAR_RF - CAR_R), axis="0 1 0", limit=spin.format(10))
    return text + _two_joint_arm("arm_mount") + "</robot>\n"


def _car_part(text=None, **kw):
    return mm.urdf_robot.platform_from_urdf(text or car_urdf(), platform="car_like", wheels=CAR_WHEELS,
                                            steering=CAR_STEERING, tip_link="tool0", **kw)


def test_car_base_from_its_urdf_equals_the_sums_written_here():
    part = _car_part()
    p = part.platform
    assert isinstance(p, mm.CarLikePlatform)
    assert (p.L, p.b, p.b_f, p.r, p.r_f) == pytest.approx((CAR_L, CAR_B, CAR_BF, CAR_R, CAR_RF), rel=1e-12)
    # chassis 20 kg at (0.25, 0, 0.15), mast 1 kg at (0.4, 0, 0.4), arm mount 0.5 kg at (0.3, 0, 0.25)
    m_c = 21.5
    d_c = (20 * 0.25 + 1 * 0.4 + 0.5 * 0.3) / m_c
    I_c = 0.8 + 20 * (0.25 - d_c) ** 2 + 0.001 + 1 * (0.4 - d_c) ** 2 + 0.001 + 0.5 * (0.3 - d_c) ** 2
    assert (p.m_c, p.d_c, p.I_c) == pytest.approx((m_c, d_c, I_c), rel=1e-12)
    assert (p.m_w, p.I_w, p.I_wd, p.m_f, p.I_f, p.I_fd, p.m_k, p.I_k) == pytest.approx(
        (1.0, 0.0032, 0.0016, 0.8, 0.0026, 0.0013, 0.3, 0.0015), rel=1e-12)
    # the stop: the inner front wheel reaches its 0.7 rad there (Ackermann), the outer stays inside
    inner_right, inner_left = (float(a) for a in p.wheel_steering_angles(-p.beta_max)), \
        (float(a) for a in p.wheel_steering_angles(p.beta_max))
    assert max(abs(a) for a in inner_left) == pytest.approx(CAR_STOP, rel=1e-12)
    assert max(abs(a) for a in inner_right) == pytest.approx(CAR_STOP, rel=1e-12)
    # drive: half the torque on each rear wheel (10 N m each); steering at β = 0: the two joints' 5 N m
    assert p.effort_limits == (20.0, 10.0) and p.velocity_limits == (40.0, 2.0)
    np.testing.assert_allclose(part.mount_xyz, [0.3, 0.0, 0.25 - CAR_R], atol=1e-15)  # from the rear-axle midpoint


def test_car_robot_rolls_as_its_files_wheels_do():
    """Each wheel's rim speed ``r φ̇`` equals its centre's velocity along its heading, from the
    file's wheel positions: the rear wheels at (0, ±b), the front ones at (L, ±b_f) steered by β_i."""
    robot = mm.robot_from_urdf(car_urdf(), platform="car_like", wheels=CAR_WHEELS, steering=CAR_STEERING,
                               tip_link="tool0")
    assert robot.u_names[:2] == ("tau_drive", "tau_steer")
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-1, 1, robot.nq)
        q[3] = rng.uniform(-0.5, 0.5)
        v = rng.normal()
        qdot = np.asarray(robot.dynamics.G(q)).dot(np.r_[v, rng.normal(size=robot.nz - 1)])
        omega = v * np.tan(q[3]) / CAR_L
        centre = lambda x, y: np.array([v - omega * y, omega * x])  # noqa: E731 (platform axes)
        assert qdot[4] * CAR_R == pytest.approx(centre(0, -CAR_B)[0], rel=1e-12)
        assert qdot[5] * CAR_R == pytest.approx(centre(0, CAR_B)[0], rel=1e-12)
        steered = [float(a) for a in robot.platform.wheel_steering_angles(q[3])]
        for k, y, beta_i in ((6, -CAR_BF, steered[0]), (7, CAR_BF, steered[1])):
            c = centre(CAR_L, y)  # rolls along the steered wheel's heading, no lateral slip (Ackermann)
            assert np.sin(beta_i) * c[0] - np.cos(beta_i) * c[1] == pytest.approx(0.0, abs=1e-12)
            assert qdot[k] * CAR_RF == pytest.approx(np.linalg.norm(c) * np.sign(v), rel=1e-10)


@pytest.mark.parametrize("edit, match", [
    (('name="front_left_steering_joint" type="revolute"', 'name="front_left_steering_joint" type="prismatic"'),
     "front left steering joint 'front_left_steering_joint' is prismatic, not a revolute joint"),
    (('name="rear_left_wheel_joint" type="continuous"', 'name="rear_left_wheel_joint" type="fixed"'),
     "wheel joint 'rear_left_wheel_joint' is fixed, not a continuous joint"),
    (('<origin xyz="0.0 0.0 -0.009999999999999995"', '<origin xyz="0.03 0.0 -0.009999999999999995"'),
     "steering joint 'front_right_steering_joint' turns about a vertical 0.03 m from the centre of wheel"),
    (('<origin xyz="0.4 0 0.3"', '<origin xyz="0.4 0.1 0.3"'), "mass centre is .* m off the centre line"),
])
def test_bad_car_declarations_are_refused_naming_the_joint(edit, match):
    text = car_urdf()
    assert edit[0] in text, edit[0]
    with pytest.raises(mm.ModelError, match=match):
        _car_part(text.replace(*edit, 1))


def test_car_needs_its_steering_joints_and_the_others_none():
    with pytest.raises(mm.ModelError, match=r"'car_like' needs steering=\(front right, front left\)"):
        mm.urdf_robot.platform_from_urdf(car_urdf(), platform="car_like", wheels=CAR_WHEELS, tip_link="tool0")
    with pytest.raises(mm.ModelError, match="'omni' has no steering joints"):
        mm.urdf_robot.platform_from_urdf(omni_urdf(), platform="omni", wheels=OMNI_WHEELS, steering=CAR_STEERING,
                                         tip_link="tool0")


def test_scenario_files_read_the_other_classes_from_a_urdf(tmp_path):
    """``[robot] urdf = …, platform = "omni"`` builds the omni robot with the file's limits refused;
    a car-like robot without its ``steering`` joints is refused at that key."""
    from mm_casadi.scenario_file import load_scenario

    (tmp_path / "omni.urdf").write_text(omni_urdf())
    (tmp_path / "car.urdf").write_text(car_urdf())
    text = '''name = "omni_urdf"
[robot]
name = "omni_urdf"
urdf = "omni.urdf"
platform = "omni"
wheels = ["wheel_1_joint", "wheel_2_joint", "wheel_3_joint"]
tip_link = "tool0"
[outputs]
name = "omni_task"
y1 = [{ type = "world_point", axes = "XY" }, { type = "heading" }]
y2 = [{ type = "joint_coordinates" }]
[controller]
Kp = 25.0
Kd = 10.0
[trajectory]
name = "drive"
y = ["0.1*t", "0", "0.2*t", "0.3", "0.4"]
[initial]
q = [0, 0, 0, 0, 0, 0, 0.3, 0.4]
z = [0, 0, 0, 0, 0]
'''
    (tmp_path / "omni.toml").write_text(text)
    run = load_scenario(tmp_path / "omni.toml")
    assert isinstance(run.scenario.robot.platform, mm.OmniPlatform)
    assert run.scenario.controller.policy.torque_limits == (8.0, 8.0, 8.0, 40.0, 20.0)
    car = text.replace('platform = "omni"', 'platform = "car_like"').replace('"omni.urdf"', '"car.urdf"').replace(
        '["wheel_1_joint", "wheel_2_joint", "wheel_3_joint"]', "[" + ", ".join(f'"{w}"' for w in CAR_WHEELS) + "]")
    (tmp_path / "car.toml").write_text(car)
    with pytest.raises(mm.ScenarioFileError, match="robot.steering.*front right, front left steering joints"):
        load_scenario(tmp_path / "car.toml")
