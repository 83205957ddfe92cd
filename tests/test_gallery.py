"""Robots other than the paper's: each gallery robot against independent truth (closed forms,
energy, statics written here), the arm routes (DH, URDF) against the hand-built RTR, and the
typed refusals of bad descriptions."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.paper import rtr_dh_rows, rtr_urdf
from mm_casadi.regularity import preflight, sweep_joint_space, sweep_platform_frame, zero_dynamics

SCENARIOS = {"paper": mm.paper_scenario, "rrr_unicycle": mm.rrr_unicycle_scenario,
             "urdf_offset": mm.urdf_offset_scenario, "omni": mm.omni_scenario}


@pytest.fixture(scope="module", params=list(SCENARIOS))
def scenario(request):
    return SCENARIOS[request.param]()


@pytest.fixture(scope="module")
def run(scenario):
    return scenario.run()


def states(robot, n, seed=0):
    return list(mm.random_states(robot.arm, robot.n_platform, robot.nz, n, seed=seed))


def num(x):
    return np.asarray(x, dtype=float)


# --- every gallery robot -------------------------------------------------------------

@pytest.mark.slow
def test_errors_follow_the_closed_form_over_the_whole_run(scenario, run):
    assert run.completed, run.event and run.event.message
    deviation = np.abs(run.e - run.closed_form(scenario.controller.Kp, scenario.controller.Kd)).max()
    assert np.abs(run.e[0]).max() > 0.01  # a real transient, not e ≡ 0
    assert deviation < 1e-9  # measured 7e-12 … 2e-11 (CVODES, rtol 1e-12)


def test_constraints_and_inertia(scenario):
    robot = scenario.robot
    for q, _, _ in states(robot, 20):
        np.testing.assert_allclose(num(robot.dynamics.A(q)) @ num(robot.dynamics.G(q)), 0, atol=1e-12)
        Q = num(robot.dynamics.Q_star(q))
        np.testing.assert_allclose(Q, Q.T, atol=1e-13)
        assert np.linalg.eigvalsh(Q).min() > 1e-6


def test_energy_is_conserved_without_inputs(scenario):
    """u = 0 with gravity on: the constraints do no work, T + V stays constant."""
    robot = scenario.robot
    q0, z0, _ = states(robot, 1, seed=3)[0]
    x = ca.SX.sym("x", robot.nq + robot.nz)
    qdot, zdot = robot.dynamics.forward(x[:robot.nq], x[robot.nq:], ca.DM.zeros(robot.nz))
    grid = np.linspace(0, 2.0, 41)
    F = ca.integrator("free", "cvodes", {"x": x, "ode": ca.vertcat(qdot, zdot)}, 0.0, grid[1:],
                      {"abstol": 1e-12, "reltol": 1e-12})
    X = np.hstack([np.r_[q0, z0][:, None], num(F(x0=np.r_[q0, z0])["xf"])])
    E = num(robot.dynamics.energy.map(X.shape[1])(X[:robot.nq], X[robot.nq:])).ravel()
    kinetic = 0.5 * z0 @ num(robot.dynamics.Q_star(q0)) @ z0
    assert np.abs(E - E[0]).max() < 1e-8 * max(1.0, kinetic)


def _link_heights_rtr(params_arm, q_r):
    """Mass-centre heights of the RTR's links, by hand: column at 0, link 2 at θ2, link 3 at
    θ2 + (l3/2) sin θ3."""
    return np.array([0.0, q_r[1], q_r[1] + params_arm["l3"] / 2 * np.sin(q_r[2])])


def _dh_heights(rows, mount, q_r):
    """Mass-centre heights of a DH arm by plain 4×4 products (independent of the package)."""
    T = np.eye(4)
    T[:3, 3] = mount
    heights = []
    for row, q in zip(rows, q_r):
        theta = row.get("theta", 0.0) + (q if row.get("type", "revolute") == "revolute" else 0.0)
        d = row.get("d", 0.0) + (q if row.get("type") == "prismatic" else 0.0)
        a, alpha = row.get("a", 0.0), row.get("alpha", 0.0)
        ct, st, ca_, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array([[ct, -st * ca_, st * sa, a * ct], [st, ct * ca_, -ct * sa, a * st],
                          [0, sa, ca_, d], [0, 0, 0, 1]])
        heights.append((T @ np.r_[row["com"], 1.0])[2])
    return np.array(heights)


def test_holding_torques_equal_statics_by_virtual_work(scenario):
    """At rest, u_r = Σ_links m g ∂z_link/∂q_r (heights by hand or by DH products written here,
    derivatives by central differences); the platform needs no torque on level ground."""
    robot = scenario.robot
    g = robot.params.g if robot.params else 9.81
    arm = robot.arm
    if isinstance(arm, mm.RTRArm) or robot.name == "rtr_urdf_offset":
        P = mm.RobotParameters()
        masses = np.array([P.m1, P.m2, P.m3])
        heights = lambda q_r: _link_heights_rtr({"l3": P.l3}, q_r)  # noqa: E731
    else:
        rows = mm.rrr_dh_rows()
        masses = np.array([r["mass"] for r in rows])
        heights = lambda q_r: _dh_heights(rows, (0.15, 0.0, 0.1), q_r)  # noqa: E731
    h = 1e-6
    for q, _, _ in states(robot, 5, seed=9):
        u = num(robot.dynamics.inverse(q, np.zeros(robot.nz), np.zeros(robot.nz))).ravel()
        q_r = q[robot.n_platform:]
        want = [g * masses @ (heights(q_r + h * e) - heights(q_r - h * e)) / (2 * h) for e in np.eye(len(q_r))]
        m = robot.nz - len(q_r)
        np.testing.assert_allclose(u[m:], want, atol=1e-7)
        np.testing.assert_allclose(u[:m], 0.0, atol=1e-10)


@pytest.mark.slow
def test_the_run_stays_regular_and_its_pre_flight_agrees(scenario, run):
    report = preflight(scenario.controller.outputs, scenario.trajectory, scenario.t_final,
                       q_r0=scenario.q0[scenario.robot.n_platform:])
    assert report.regular and report.reachable.all()
    for name, threshold in zip(scenario.controller.outputs.condition_names, scenario.controller.thresholds):
        assert np.abs(report.margins[name]).min() > threshold


# --- the robots' own regularity conditions --------------------------------------------

def test_offset_axle_det_Phi_m_is_the_distance_from_the_axle():
    s = mm.urdf_offset_scenario()
    robot, out = s.robot, s.controller.outputs
    b, d = robot.platform.b, robot.platform.d
    for q, _, _ in states(robot, 30, seed=4):
        x_p = float(ca.Function("x", [robot.q], [robot.end_effector_local()[0]])(q))
        det_m = float(out.functions["margins"](q)[0])
        assert det_m == pytest.approx(-(2 / b) * (x_p + d), rel=1e-10, abs=1e-12)
        margin = float(out.functions["conditions"](q, np.zeros(robot.nz))[0])
        assert margin == pytest.approx(x_p + d, rel=1e-10, abs=1e-12)  # metres from the axle
    assert "axle" in out.conditions[0].meaning and out.conditions[0].unit == "m"


def test_omni_platform_has_constant_det_Phi_m_and_no_zero_dynamics():
    s = mm.omni_scenario()
    out = s.controller.outputs
    dets = [float(out.functions["margins"](q)[0]) for q, _, _ in states(s.robot, 20, seed=5)]
    np.testing.assert_allclose(dets, 1.0, rtol=1e-12)
    zd = zero_dynamics(out, s.trajectory, 4.0, q_r0=s.q0[s.robot.n_platform:])
    assert zd.dtheta_dot_dtheta is None
    np.testing.assert_allclose(zd.theta, 0.8 * zd.t, atol=1e-8)  # θ is an output: it is θ_d


def test_rrr_arm_margin_is_its_lever_arm_closed_form():
    """For the elbow arm det Φ_r = a2 a3 sin q3 (a2 cos q2 + a3 cos(q2 + q3)) (wrist distance from
    the base axis times the elbow's lever arm); the arm margin is its cube root [m]."""
    s = mm.rrr_unicycle_scenario()
    robot, out = s.robot, s.controller.outputs
    for q, _, _ in states(robot, 30, seed=6):
        q2, q3 = q[6], q[7]
        want = 0.30 * 0.25 * np.sin(q3) * (0.30 * np.cos(q2) + 0.25 * np.cos(q2 + q3))
        det_r = float(out.functions["margins"](q)[1])
        assert abs(det_r) == pytest.approx(abs(want), rel=1e-9, abs=1e-14)
        assert abs(float(out.functions["conditions"](q, np.zeros(5))[1])) == pytest.approx(abs(want) ** (1 / 3), rel=1e-9)


@pytest.mark.slow
def test_sweeps_pre_flight_and_zero_dynamics_work_for_the_rrr_robot():
    s = mm.rrr_unicycle_scenario()
    out = s.controller.outputs
    angles = np.linspace(-np.pi, np.pi, 25)
    joint = sweep_joint_space(out, {"q2": angles, "q3": angles}, fixed={"q1": 0.3})
    assert joint.shape == (25, 25) and 0.3 < joint.fraction_regular < 1.0
    q3_axis = joint.axes["q3"]
    assert not joint.regular[:, np.argmin(np.abs(q3_axis))].any()  # the straight elbow q3 = 0
    plane = sweep_platform_frame(out, np.linspace(0.0, 0.8, 9), np.linspace(-0.4, 0.4, 9), 0.35)
    assert plane.reachable.any() and not plane.reachable.all()
    zd = zero_dynamics(out, s.trajectory, s.t_final, theta0=0.1, q_r0=s.q0[s.robot.n_platform:])
    assert np.all(zd.dtheta_dot_dtheta < 0)  # the tool leads the axle forward: a stable heading
    y = num(out.functions["y"].map(zd.t.size)(zd.q.T)).T
    np.testing.assert_allclose(y, s.trajectory(zd.t)[0], atol=1e-8)


def test_tool_angle_outputs_report_their_representation_singularity():
    robot = mm.paper_robot()
    spec = mm.OutputSpec("angles", (mm.WorldPoint("tool", axes="XY"),),
                         (mm.PlatformPoint("tool", axes="z"), mm.ToolAngle("yaw"), mm.ToolAngle("pitch")))
    out = mm.output_map(robot, spec)  # z_p, yaw = θ1, pitch = θ3: Φ_r is triangular, det Φ_r = 1
    assert out.condition_names == ("platform", "arm", "representation")
    controller = mm.DecouplingController(robot, out, 10, 10)
    q = np.r_[0, 0, 0, 0, 0, 0.3, 0.1, -np.pi / 2 + 1e-4]  # link 3 vertical: pitch is ill-defined
    with pytest.raises(mm.SingularConfigurationError, match="representation"):
        controller.torque(q, np.zeros(5), np.zeros(5), np.zeros(5), np.zeros(5))
    yaw, pitch = num(ca.Function("p", [robot.q], [out.y[3:]])(np.r_[0, 0, 0, 0, 0, 0.3, 0.1, 0.7])).ravel()
    assert (yaw, pitch) == (pytest.approx(0.3, abs=1e-12), pytest.approx(0.7, abs=1e-12))
    margins = out.functions["conditions"](np.r_[0, 0, 0, 0, 0, 0.3, 0.1, 0.7], np.zeros(5))
    # the representation margin is the angle [rad] between the x axis and the vertical, π/2 − |pitch|
    assert float(margins[2]) == pytest.approx(np.pi / 2 - 0.7, rel=1e-12) and abs(float(margins[1])) == pytest.approx(1.0)
    assert out.conditions[2].unit == "rad" and out.units == ("m", "m", "m", "rad", "rad")


# --- the arm routes ---------------------------------------------------------------

@pytest.mark.parametrize("route", ["dh", "urdf_text", "urdf_file"])
def test_serial_arm_routes_reproduce_the_hand_built_rtr(route):
    P = mm.RobotParameters(a=0.25, l2=0.35, m3=0.7)
    reference = mm.paper_robot(params=P)
    arm = {"dh": lambda: mm.SerialArm.from_dh(rtr_dh_rows(P), mount=(P.a, 0, 0)),
           "urdf_text": lambda: mm.SerialArm.from_urdf(rtr_urdf(P), mount=(P.a, 0, 0)),
           "urdf_file": lambda: mm.SerialArm.from_urdf(str(mm.RTR_URDF), mount=(0.2, 0, 0))}[route]()
    if route == "urdf_file":
        reference = mm.paper_robot()
    robot = mm.build_model("rtr_serial", reference.platform, arm, reference.params.g)
    ours, theirs = mm.mazur_outputs(robot), mm.mazur_outputs(reference)
    for q, _, _ in states(reference, 20, seed=2):
        np.testing.assert_allclose(num(robot.dynamics.M(q)), num(reference.dynamics.M(q)), atol=1e-12)
        np.testing.assert_allclose(num(robot.dynamics.D(q)), num(reference.dynamics.D(q)), atol=1e-12)
        np.testing.assert_allclose(num(ours.functions["y"](q)), num(theirs.functions["y"](q)), atol=1e-12)
    assert robot.arm.joint_names == ("theta1", "theta2", "theta3")


def test_urdf_limits_and_the_shipped_file():
    assert mm.RTR_URDF.read_text() == rtr_urdf(), "mm_casadi/data/rtr_arm.urdf is stale: rewrite it with rtr_urdf()"
    arm = mm.SerialArm.from_urdf(str(mm.RTR_URDF))
    np.testing.assert_allclose(arm.joint_limits, [[-np.inf, np.inf], [-0.5, 0.5], [-np.pi, np.pi]])
    assert arm.joint_types == ("revolute", "prismatic", "revolute")
    assert arm.input_names == ("tau_theta1", "f_theta2", "tau_theta3")


def test_urdf_fixed_joints_are_merged_into_their_link():
    """A payload fixed to link 3 at the tool adds its mass there: M equals the RTR with the
    lumped link (mass centre and inertia by the parallel-axis theorem, written here)."""
    P = mm.RobotParameters()
    text = rtr_urdf(P).replace('<link name="tool">\n    <inertial>\n      <origin xyz="0 0 0"/>\n      <mass value="0.0"/>',
                               '<link name="tool">\n    <inertial>\n      <origin xyz="0 0 0"/>\n      <mass value="0.3"/>')
    assert text != rtr_urdf(P)
    arm = mm.SerialArm.from_urdf(text, mount=(P.a, 0, 0))
    m = P.m3 + 0.3
    com = (P.m3 * P.l3 / 2 + 0.3 * P.l3) / m  # along link 3
    I3 = P.I3 + P.m3 * (P.l3 / 2 - com) ** 2 + 0.3 * (P.l3 - com) ** 2
    lumped = mm.RTRArm(a=P.a, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=m, I3=I3)
    # RTRArm puts link 3's mass centre at l3/2: compare with a DH arm whose com is where we put it
    rows = rtr_dh_rows(P)
    rows[2] = dict(rows[2], mass=m, com=(com - P.l3, 0, 0), inertia=(0, I3, I3))
    dh = mm.SerialArm.from_dh(rows, mount=(P.a, 0, 0))
    platform = mm.paper_robot().platform
    a, b = (mm.build_model("x", platform, x, P.g) for x in (arm, dh))
    for q, _, _ in states(a, 10, seed=8):
        np.testing.assert_allclose(num(a.dynamics.M(q)), num(b.dynamics.M(q)), atol=1e-12)
    assert lumped.m3 == pytest.approx(0.8)


# --- typed refusals -------------------------------------------------------------------

def test_a_wrong_invariant_coordinate_is_refused():
    class Tilted(mm.UnicyclePlatform):
        """Bumpy ground: the chassis height depends on x, so x is not invariant."""

        def bodies(self, q_m):
            chassis, *wheels = super().bodies(q_m)
            bumpy = mm.bodies.RigidBody("chassis", self.m_p, chassis.inertia,
                                 chassis.position + ca.vertcat(0, 0, 0.1 * ca.sin(q_m[0])), chassis.rotations)
            return [bumpy, *wheels]

    platform = Tilted(**mm.UnicyclePlatform.default_parameters())
    with pytest.raises(mm.ModelError, match="'x' invariant"):
        mm.build_model("bumpy", platform, mm.paper_robot().arm, 9.81)


def test_a_urdf_without_mass_where_one_is_needed_is_refused():
    text = rtr_urdf().replace('<mass value="0.5"/>', '<mass value="0.0"/>').replace(
        'iyy="0.0017" iyz="0" izz="0.0017"', 'iyy="0.0" iyz="0" izz="0.0"')
    arm = mm.SerialArm.from_urdf(text, mount=(0.2, 0, 0))
    with pytest.raises(mm.ModelError, match="dtheta3"):
        mm.build_model("massless", mm.paper_robot().platform, arm, 9.81)


@pytest.mark.parametrize("edit, match", [
    (('type="prismatic"', 'type="planar"'), "planar"),
    (('<joint name="theta1" type="continuous">', '<joint name="theta1" type="floating">'), "floating"),
    (("<robot", "<rob"), "cannot read URDF"),
])
def test_bad_urdfs_are_refused(edit, match):
    with pytest.raises(mm.ModelError, match=match):
        mm.SerialArm.from_urdf(rtr_urdf().replace(*edit))


def test_bad_dh_rows_and_tip_links_are_refused():
    with pytest.raises(mm.ModelError, match="spherical"):
        mm.SerialArm.from_dh([dict(type="spherical", mass=1.0)])
    with pytest.raises(mm.ModelError, match="unknown key"):
        mm.SerialArm.from_dh([dict(type="revolute", lenght=0.3)])
    with pytest.raises(mm.ModelError, match="tip_link"):
        mm.SerialArm.from_urdf(rtr_urdf(), tip_link="nowhere")


def test_output_counts_and_frames_are_checked():
    robot = mm.omni_scenario().robot
    with pytest.raises(mm.OutputSpecificationError, match="y1 needs 3 entries"):
        mm.mazur_outputs(robot)  # two world outputs on a three-input platform
    with pytest.raises(mm.OutputSpecificationError, match="unknown frame 'hand'"):
        mm.output_map(robot, y1=(mm.WorldPoint("hand"), mm.Heading()), y2=mm.PlatformPoint())


def test_a_structurally_singular_output_choice_is_refused_naming_the_input():
    robot = mm.paper_robot()
    out = mm.output_map(robot, y1=mm.WorldPoint("tool"), y2=mm.JointCoordinates(("theta1", "theta1", "theta3")))
    assert out.structure.singular and out.structure.unseen_inputs == ("dtheta2",)
    with pytest.raises(mm.StructurallySingularError, match="dtheta2") as info:
        mm.DecouplingController(robot, out, 1, 1)
    assert (info.value.rank, info.value.size) == (4, 5)


# --- compiled, for another robot ------------------------------------------------------

@pytest.mark.slow
def test_another_robot_compiles_beside_the_papers(build_dir):
    s = mm.rrr_unicycle_scenario()
    paper = mm.paper_scenario()
    cc = mm.compile_controller(s.controller, s.trajectory, build_dir=build_dir)
    cp = mm.compile_controller(paper.controller, paper.trajectory, build_dir=build_dir)
    assert cc.library.path != cp.library.path and cc.name == "rrr_unicycle"
    yd = s.trajectory(0.3)
    np.testing.assert_allclose(cc.torque(s.q0, s.z0, *yd), s.controller.torque(s.q0, s.z0, *yd), rtol=1e-10)
    run = cc.simulate(s.q0, s.z0, t_final=1.0)
    assert run.completed and np.abs(run.e - run.closed_form(s.controller.Kp, s.controller.Kd)).max() < 1e-7


@pytest.mark.slow
def test_cli_gallery_writes_figures_and_summary(tmp_path, capsys):
    import json

    from mm_casadi.cli import main

    assert main(["gallery", "--out", str(tmp_path), "--t-final", "0.5"]) == 0  # the whole runs: above
    summary = json.loads((tmp_path / "gallery.json").read_text())
    assert set(summary) == set(SCENARIOS)
    assert all(row["t_final"] == row["t_reached"] == 0.5 for row in summary.values())
    assert all(row["completed"] and row["max_deviation_from_closed_form"] < 1e-9 for row in summary.values())
    assert (tmp_path / "gallery_postures.png").stat().st_size > 10_000
    assert "omni" in capsys.readouterr().out


@pytest.mark.slow
def test_objects_holding_casadi_graphs_compare_by_identity():
    """`==` on robots, outputs, controllers, trajectories and results must not raise (CasADi SX
    and NumPy arrays have no truth value): they compare by identity."""
    s = mm.paper_scenario(t_final=0.01)
    r = s.run()
    for obj in (s.robot, s.controller.outputs, s.controller, s.trajectory, r, s.controller.outputs.structure,
                s.robot.dynamics, s):
        assert obj == obj and obj != mm.paper_scenario().robot
