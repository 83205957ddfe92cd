"""Body poses that the dynamics cannot see (URDF export and the figures depend on them):
link 3's axis along the link, each wheel on its own side and rolling with its own angle."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from conftest import random_state


@pytest.fixture(scope="module")
def poses():
    """``q -> (position, rotation)`` of each body, keyed by name, and the model."""
    robot = mm.paper_robot(a=0.15, l2=0.35, l3=0.25, b=0.22, r=0.07)  # every length distinct
    bodies = robot.platform.bodies(robot.q_m) + robot.arm.bodies(robot.q_r, *robot.platform.frame(robot.q_m))
    functions = {body.name: ca.Function(body.name, [robot.q], [body.position, body.rotation]) for body in bodies}
    return robot, {name: (lambda q, f=f: tuple(np.array(v, dtype=float) for v in f(q))) for name, f in functions.items()}


def platform_frame(q):
    c, s = np.cos(q[2]), np.sin(q[2])
    return np.array([q[0], q[1], 0.0]), np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_body_names(poses):
    _, pose = poses
    assert {"chassis", "wheel_R", "wheel_L", "link1", "link2", "link3"} <= set(pose)


def test_link_axes_lie_along_the_links(poses, rng):
    """Link 2 from the column to its tip, link 3 from there to the end-effector (body x axes
    of the slender rods), mass centres at the midpoints; by hand from the joint values."""
    robot, pose = poses
    P = robot.params
    ee = ca.Function("ee", [robot.q], [robot.end_effector_world()])
    for _ in range(20):
        q, _ = random_state(rng, robot)
        origin, R = platform_frame(q)
        psi, theta2, theta3 = q[2] + q[5], q[6], q[7]
        base = origin + R @ [P.a, 0, 0]
        radial = np.array([np.cos(psi), np.sin(psi), 0.0])
        tip = base + P.l2 * radial + [0, 0, theta2]
        end = np.array(ee(q), dtype=float).ravel()
        link3 = np.cos(theta3) * radial + [0, 0, np.sin(theta3)]  # up for θ3 > 0
        np.testing.assert_allclose(end, tip + P.l3 * link3, atol=1e-14)
        position, rotation = pose["link3"](q)
        np.testing.assert_allclose(rotation[:, 0], link3, atol=1e-14)
        np.testing.assert_allclose(position.ravel(), tip + P.l3 / 2 * link3, atol=1e-14)
        position, rotation = pose["link2"](q)
        np.testing.assert_allclose(rotation[:, 0], radial, atol=1e-14)
        np.testing.assert_allclose(position.ravel(), base + P.l2 / 2 * radial + [0, 0, theta2], atol=1e-14)
        np.testing.assert_allclose(pose["link1"](q)[0].ravel(), base, atol=1e-14)


@pytest.mark.parametrize("side, lateral, spin", [("wheel_R", -1, 3), ("wheel_L", +1, 4)])
def test_wheels_sit_on_their_side_and_roll_with_their_own_angle(poses, rng, side, lateral, spin):
    """The right wheel at y_p = −b, the left at +b, each spinning about the axle (body y) with
    its own angle; under q̇ = G z its centre moves forward at r φ̇ of that wheel (rolling)."""
    robot, pose = poses
    P = robot.params
    G = robot.dynamics.G
    for _ in range(20):
        q, z = random_state(rng, robot)
        origin, R = platform_frame(q)
        position, rotation = pose[side](q)
        np.testing.assert_allclose(R.T @ (position.ravel() - origin), [0, lateral * P.b, 0], atol=1e-14)
        np.testing.assert_allclose(rotation[:, 1], R[:, 1], atol=1e-14)  # spin axis = the axle
        h = 1e-6
        turned = q.copy()
        turned[spin] += h
        assert np.abs(pose[side](turned)[1] - rotation).max() > 1e-7  # its own angle spins it
        other = q.copy()
        other[7 - spin] += 0.5
        np.testing.assert_array_equal(pose[side](other)[1], rotation)  # the other wheel's does not
        qdot = np.array(G(q), dtype=float) @ z
        velocity = (pose[side](q + h * qdot)[0] - pose[side](q - h * qdot)[0]).ravel() / (2 * h)
        np.testing.assert_allclose(velocity @ R[:, 0], P.r * qdot[spin], atol=1e-8)


AXES_URDF = """<robot name="axes">
  <link name="base"/>
  <link name="slider"><inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="lateral"><inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tool"/>
  <joint name="reach" type="prismatic"><parent link="base"/><child link="slider"/>
    <origin xyz="0.1 0 0.2"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="side" type="prismatic"><parent link="slider"/><child link="lateral"/>
    <origin xyz="0 0 0.1" rpy="0 0 1.5707963267948966"/><axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="tip" type="fixed"><parent link="lateral"/><child link="tool"/><origin xyz="0.3 0 0"/></joint>
</robot>"""


@pytest.mark.slow
def test_urdf_prismatic_joints_move_along_their_own_axes():
    """Axis ``1 0 0`` moves the tool along x; axis ``0 -1 0`` in a frame yawed by 90° moves it
    along +x too (its −y is the parent's +x); the tool 0.3 m along the yawed x is +y. By hand:
    ``tool = (0.1 + q1 + q2, 0.3, 0.3)``."""
    pytest.importorskip("yourdfpy")
    arm = mm.SerialArm.from_urdf(AXES_URDF)
    assert arm.joint_types == ("prismatic", "prismatic")
    q = ca.SX.sym("q", 2)
    tool = ca.Function("tool", [q], [arm.frames(q)["tool"][0]])
    for q1, q2 in [(0.0, 0.0), (0.15, 0.0), (0.0, -0.12), (0.07, 0.05)]:
        np.testing.assert_allclose(np.asarray(tool([q1, q2])).ravel(), [0.1 + q1 + q2, 0.3, 0.3], atol=1e-15)


def test_six_inertia_values_are_read_in_urdf_order():
    """``(ixx, ixy, ixz, iyy, iyz, izz)`` (URDF's order), every value distinct, against the tensor
    written out by hand."""
    inertial = mm.Inertial(1.0, inertia=[0.5, 0.01, 0.02, 0.4, 0.03, 0.3])
    np.testing.assert_array_equal(inertial.inertia, [[0.5, 0.01, 0.02], [0.01, 0.4, 0.03], [0.02, 0.03, 0.3]])


def test_a_missing_urdf_extra_gives_a_command_that_installs_it_here(monkeypatch):
    """From a checkout (``make run`` installs the core only) ``pip install 'mm_casadi[urdf]'``
    would look for the package elsewhere: the hint installs this checkout's extra into this
    interpreter."""
    import sys
    from pathlib import Path

    monkeypatch.setitem(sys.modules, "yourdfpy", None)  # import yourdfpy raises ImportError
    with pytest.raises(mm.ModelError, match="needs yourdfpy") as info:
        mm.SerialArm.from_urdf(AXES_URDF)
    root = Path(mm.__file__).resolve().parent.parent
    assert f"{sys.executable} -m pip install -e '{root}[urdf]'" in str(info.value)
    assert 'urdf = ["yourdfpy' in (root / "pyproject.toml").read_text()  # the extra exists there


def test_arms_and_their_parts_have_concise_reprs():
    """A repr is read in a console: the joints by name and type, the mass, not every array."""
    pytest.importorskip("yourdfpy")
    arm = mm.SerialArm.from_urdf(AXES_URDF)
    text = repr(arm)
    assert len(text) < 200 and "2 joints: reach (prismatic), side (prismatic)" in text and "2 kg" in text
    assert repr(arm.joints[1]).startswith("Joint('side', prismatic, axis [0.0, -1.0, 0.0], link 'lateral', 1 kg")
    assert "principal [0.01, 0.01, 0.01] kg m^2" in repr(arm.joints[1].inertial)
