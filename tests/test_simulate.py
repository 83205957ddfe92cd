"""Closed loop: errors against the closed form of ë + K_d ė + K_p e = 0, zero dynamics, events."""
import csv
import math

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm

ISSUE_HEADER = ("t,x,y,theta,phi_R,phi_L,theta1,theta2,theta3,eta1,eta2,dtheta1,dtheta2,dtheta3,"
                "y1,y2,y3,y4,y5,yd1,yd2,yd3,yd4,yd5,e1,e2,e3,e4,e5,u1,u2,u3,u4,u5,det_Phi_m,det_Phi_r")


@pytest.fixture(scope="module")
def paper_run():
    return mm.paper_scenario().run()


def closed_form_deviation(result, Kp, Kd):
    ref = mm.closed_form_error(result.e[0], result.e_dot[0], Kp, Kd, result.t)
    return np.abs(result.e - ref).max()


@pytest.mark.slow
def test_paper_errors_follow_closed_form(paper_run):
    assert paper_run.completed and paper_run.t[-1] == pytest.approx(10.0)
    assert closed_form_deviation(paper_run, 100, 100) < 1e-8
    np.testing.assert_allclose(paper_run.e[0], [0.2, 0.3, -0.3, 0.6, 0.0], atol=1e-15)
    assert np.all(np.isfinite(paper_run.u)) and np.abs(paper_run.e[-1]).max() < 1e-4


def wavy_trajectory():
    t = ca.SX.sym("t")
    return mm.DesiredTrajectory(t, ca.vertcat(0.5 * t + 0.2 * ca.sin(t), 0.4 * ca.sin(0.5 * t),
                                              0.45 + 0.05 * ca.cos(3 * t), 0.2 * ca.sin(t), 0.05 * ca.sin(2 * t)))


@pytest.mark.slow
@pytest.mark.parametrize("Kp, Kd", [(25.0, 10.0), ([4.0, 9.0, 16.0, 25.0, 36.0], [4.0, 6.0, 8.0, 10.0, 12.0])])
def test_other_gains_and_trajectory_follow_closed_form(Kp, Kd):
    robot = mm.paper_robot()
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), Kp, Kd)
    q0 = mm.paper_scenario().q0
    result = mm.simulate(robot, controller, wavy_trajectory(), 6.0, q0, np.zeros(5))
    assert result.completed
    assert np.abs(result.e - result.closed_form()).max() < 1e-8  # the result knows its gains


@pytest.mark.slow
def test_rk4_agrees_with_cvodes(paper_run):
    rk4 = mm.paper_scenario(t_final=2.0).run(method="rk4", dt=1e-3)
    n = rk4.t.size
    np.testing.assert_allclose(rk4.q, paper_run.q[:n], atol=1e-7)
    assert closed_form_deviation(rk4, 100, 100) < 1e-7


@pytest.mark.slow
def test_heading_obeys_zero_dynamics_identity(paper_run):
    """θ̇ = (−sin θ Ẋ + cos θ Ẏ − ẏ_p)/x_p holds at every sample of any motion."""
    b = mm.paper_robot().params.b
    theta, dtheta = paper_run.q[:, 2], (paper_run.z[:, 0] - paper_run.z[:, 1]) / b
    Xd, Yd, yp_dot, xp = paper_run.y_dot[:, 0], paper_run.y_dot[:, 1], paper_run.y_dot[:, 3], paper_run.y[:, 2]
    np.testing.assert_allclose(dtheta, (-np.sin(theta) * Xd + np.cos(theta) * Yd - yp_dot) / xp, atol=1e-9)


@pytest.mark.slow
def test_heading_on_the_trajectory_is_the_zero_dynamics_solution():
    """Start exactly on y_d: then θ(t) solves θ̇ = (−2 sin θ − ẏ_pd)/x_pd, integrated apart."""
    scenario = mm.paper_scenario(t_final=4.0)
    robot = scenario.robot
    yd, yd_dot, _ = scenario.trajectory(0.0)
    joints, ok = robot.arm.inverse_kinematics(yd[2:])
    assert ok
    q0 = np.r_[yd[0] - yd[2], yd[1] - yd[3], 0.0, 0.0, 0.0, joints]
    Phi = np.array(scenario.controller.outputs.functions["Phi"](q0))
    z0 = np.linalg.solve(Phi, yd_dot)
    result = mm.simulate(robot, scenario.controller, scenario.trajectory, 4.0, q0, z0)
    assert np.abs(result.e).max() < 1e-9
    t, th = ca.SX.sym("t"), ca.SX.sym("th")
    rhs = (-ca.sin(th) * 2.0 - 0.6 * ca.sin(2 * t)) / 0.5
    F = ca.integrator("zd", "cvodes", {"t": t, "x": th, "ode": rhs}, 0.0, result.t[1:],
                      {"abstol": 1e-12, "reltol": 1e-12})
    theta_zd = np.r_[0.0, np.array(F(x0=0.0)["xf"]).ravel()]
    np.testing.assert_allclose(result.q[:, 2], theta_zd, atol=1e-8)
    assert np.ptp(theta_zd) > 0.1


@pytest.mark.slow
def test_singular_motion_stops_with_event_and_partial_result():
    robot = mm.paper_robot()
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    t = ca.SX.sym("t")
    towards_axle = mm.DesiredTrajectory(t, ca.vertcat(0.2 - 0.1 * t, 0.3, 0.2 - 0.1 * t, 0.3, 0.0))
    q0 = mm.paper_scenario().q0
    # pre-flight (on by default) refuses it up front: x_p = 0.2 − 0.1 t is 0.02 m from the axle at 1.8 s
    with pytest.raises(mm.SingularConfigurationError, match="platform") as info:
        mm.simulate(robot, controller, towards_axle, 5.0, q0, np.zeros(5))
    assert info.value.time == pytest.approx(1.8, abs=0.011)
    result = mm.simulate(robot, controller, towards_axle, 5.0, q0, np.zeros(5), preflight=False)
    assert not result.completed and result.event.condition == "platform"
    assert 1.5 < result.event.time < 2.0  # the tracked x_p reaches 0.02 m shortly after 1.8 s
    assert "platform" in result.event.message and "t = " in result.event.message
    assert np.all(np.abs(result.det_Phi_m) * robot.params.b / 2 >= controller.thresholds[0])
    for array in (result.q, result.z, result.u, result.e):
        assert np.all(np.isfinite(array)) and array.shape[0] == result.t.size


@pytest.mark.slow
def test_model_mismatch_breaks_the_closed_form_but_stays_bounded():
    scenario = mm.paper_scenario(t_final=5.0)
    plant = mm.paper_robot(m_p=24.0, m3=0.6, I_p=0.72)
    result = scenario.run(plant=plant)
    assert result.completed
    deviation = closed_form_deviation(result, 100, 100)
    assert 5e-3 < deviation < 4e-2  # measured 1.4e-2 m


@pytest.mark.parametrize("kwargs, name", [
    (dict(t_final=0.0), "t_final"), (dict(t_final=-1.0), "t_final"), (dict(q0=np.zeros(7)), "q0"),
    (dict(z0=[0, 0, 0, 0, np.nan]), "z0"), (dict(method="euler"), "method"), (dict(dt=0.0), "dt"),
    (dict(t_final=0.0105), "multiple"),
])
def test_simulate_validates_arguments(kwargs, name):
    s = mm.paper_scenario()
    args = dict(t_final=1.0, q0=s.q0, z0=s.z0) | kwargs
    with pytest.raises(ValueError, match=name):
        mm.simulate(s.robot, s.controller, s.trajectory, **args)


def test_simulate_refuses_a_singular_start():
    s = mm.paper_scenario()
    q0 = s.q0.copy()
    q0[7] = 0.0
    with pytest.raises(mm.SingularConfigurationError, match="arm") as info:
        mm.simulate(s.robot, s.controller, s.trajectory, 1.0, q0, s.z0)
    assert info.value.condition == "arm" and info.value.time == 0.0


@pytest.mark.slow
def test_csv_has_the_documented_header_and_the_data(paper_run, tmp_path):
    path = tmp_path / "trajectory.csv"
    paper_run.to_csv(path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert ",".join(rows[0]) == ISSUE_HEADER
    assert len(rows) == paper_run.t.size + 1
    last = np.array(rows[-1], dtype=float)
    np.testing.assert_allclose(last[1:9], paper_run.q[-1], rtol=1e-15)
    np.testing.assert_allclose(last[24:29], paper_run.e[-1], rtol=1e-15)


@pytest.mark.slow
def test_result_saves_and_loads_as_npz_and_csv(paper_run, tmp_path):
    paper_run.save(tmp_path / "run.npz")
    back = mm.SimulationResult.load(tmp_path / "run.npz")
    for name in ("t", "q", "z", "y", "yd", "e", "y_dot", "yd_dot", "e_dot", "u", "det_Phi_m", "det_Phi_r",
                 "Kp", "Kd"):
        np.testing.assert_array_equal(getattr(back, name), getattr(paper_run, name), err_msg=name)
    assert (back.q_names, back.z_names, back.method, back.event) == \
        (paper_run.q_names, paper_run.z_names, "cvodes", None)
    assert back.output_labels == ("X", "Y", "x_p", "y_p", "z_p")
    assert back.input_labels == ("tau_R", "tau_L", "tau_1", "f_2", "tau_3")
    assert np.abs(back.e - back.closed_form()).max() < 1e-8
    paper_run.save(tmp_path / "run.csv")
    table = mm.SimulationResult.load(tmp_path / "run.csv")
    for name in ("t", "q", "z", "y", "yd", "e", "u", "det_Phi_m", "det_Phi_r"):
        np.testing.assert_array_equal(getattr(table, name), getattr(paper_run, name), err_msg=name)
    assert table.q_names == paper_run.q_names and table.z_names == paper_run.z_names
    assert np.all(np.isnan(table.e_dot)) and table.Kp is None and table.method == "csv"
    with pytest.raises(ValueError, match="no gains"):
        table.closed_form()
    with pytest.raises(ValueError, match="no output rates"):
        table.closed_form(100, 100)
    for bad in ("run.txt", "run"):
        with pytest.raises(ValueError, match=".npz or .csv"):
            paper_run.save(tmp_path / bad)
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a simulation result"):
        mm.SimulationResult.load(tmp_path / "junk.csv")
    assert paper_run == paper_run and paper_run != back  # identity, no elementwise array compare


def test_a_stopped_run_round_trips_its_event_and_writes_strict_json(tmp_path):
    import json

    scenario = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0)
    result = scenario.run(method="rk4", chunk=50, preflight=False)  # weak gains: out of reach at 2.2 s
    assert not result.completed
    result.save(tmp_path / "stopped.npz")
    back = mm.SimulationResult.load(tmp_path / "stopped.npz")
    assert (back.event.condition, back.event.time, back.event.message) == \
        (result.event.condition, result.event.time, result.event.message)
    summary = result.summary()
    text = json.dumps(summary, allow_nan=False)  # raises on NaN or Infinity
    assert summary["t_reached"] == pytest.approx(result.t[-1]) and not summary["completed"]
    assert json.loads(text)["output_labels"][2] == "x_p"


def test_trajectory_from_a_python_function_or_a_list():
    numpy_ops = mm.DesiredTrajectory.from_function(lambda t: [2 * t, 0, 0.5, -0.3 * np.cos(2 * t), 0])
    t = ca.SX.sym("t")
    listed = mm.DesiredTrajectory(t, [2 * t, 0, 0.5, -0.3 * ca.cos(2 * t), 0])
    times = np.linspace(0.0, 3.0, 13)
    for traj in (numpy_ops, listed):
        yd, yd_dot, yd_ddot = traj(times)
        np.testing.assert_allclose(yd[:, 3], -0.3 * np.cos(2 * times), atol=1e-15)
        np.testing.assert_allclose(yd_dot[:, 3], 0.6 * np.sin(2 * times), atol=1e-15)
        np.testing.assert_allclose(yd_ddot[:, 3], 1.2 * np.cos(2 * times), atol=1e-14)
        np.testing.assert_allclose(yd[:, 0], 2 * times)
        assert traj.ny == 5 and traj == traj
    piecewise = mm.DesiredTrajectory.from_function(lambda t: np.array([ca.if_else(t < 1, t, 1.0), np.exp(-t)]))
    np.testing.assert_allclose(piecewise(np.array([0.5, 2.0]))[0], [[0.5, np.exp(-0.5)], [1.0, np.exp(-2.0)]])


@pytest.mark.parametrize("function, message", [
    (lambda t: [math.cos(t), 0], "non-finite"),  # math.* turns the symbol into NaN
    (lambda t: [t, "x"], "scalar casadi.SX"),
    (lambda t: {"X": t}, "casadi.SX column or a list"),
    (lambda t: [ca.vertcat(t, t), t], "scalar casadi.SX"),
    (42, "callable"),
])
def test_trajectory_from_a_bad_function_is_refused_clearly(function, message):
    with pytest.raises(ValueError, match=message):
        mm.DesiredTrajectory.from_function(function)
    t = ca.SX.sym("t")
    with pytest.raises(ValueError, match="scalar casadi.SX expressions"):
        mm.DesiredTrajectory(t, [t, [t]])  # not SWIG's NotImplementedError


def test_trajectory_derivatives_by_ad():
    traj = mm.paper_trajectory()
    t = np.array([0.0, 0.7, 3.1])
    yd, yd_dot, yd_ddot = traj(t)
    np.testing.assert_allclose(yd[:, 3], -0.3 * np.cos(2 * t))
    np.testing.assert_allclose(yd_dot[:, 3], 0.6 * np.sin(2 * t))
    np.testing.assert_allclose(yd_ddot[:, 3], 1.2 * np.cos(2 * t))
    np.testing.assert_allclose(yd_dot[:, 0], 2.0)
    assert traj(0.5)[0].shape == (5,)
    s = ca.SX.sym("s")
    with pytest.raises(ValueError, match="other than t"):
        mm.DesiredTrajectory(ca.SX.sym("t"), ca.vertcat(s, 1))
    with pytest.raises(ValueError, match="scalar"):
        mm.DesiredTrajectory(ca.SX.sym("t", 2), ca.SX.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        traj([0.0, np.nan])


def test_inverse_kinematics_round_trip(robot, rng):
    targets = rng.uniform([-0.3, -0.5, -0.3], [0.7, 0.5, 0.3], (200, 3))
    for branch in (-1, 1):
        joints, ok = robot.arm.inverse_kinematics(targets, branch=branch)
        assert 0 < ok.sum() < len(targets)
        f = ca.Function("fk", [robot.q], [robot.end_effector_local()])
        for p, j in zip(targets[ok][:30], joints[ok][:30]):
            np.testing.assert_allclose(np.array(f(np.r_[np.zeros(5), j])).ravel(), p, atol=1e-12)
            assert np.sign(j[2]) in (branch, 0)
        assert np.all(np.isnan(joints[~ok]))


@pytest.mark.slow
def test_integrator_failure_keeps_every_good_sample():
    """Weak gains let the arm run into θ3 = 0 between samples; CVODES fails there. The result
    keeps all samples before the failure, whatever the chunk size, names the singular condition
    it ran into and keeps the solver's whole message."""
    scenario = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0, actuator_limits=None)  # (limits: test_limits.py)
    with pytest.warns(mm.OvershootWarning), pytest.raises(mm.UnreachableTargetError) as info:
        scenario.run()  # the closed-form transient pre-flight sees it coming
    assert 2.2 < info.value.time < 2.25
    coarse, fine = scenario.run(preflight=False), scenario.run(chunk=7, preflight=False)
    assert coarse.event.condition == fine.event.condition == "arm"
    assert coarse.event.time == fine.event.time and coarse.t.size == fine.t.size
    assert coarse.t[-1] == pytest.approx(coarse.event.time - 1e-3)
    assert "integrator failed" in coarse.event.message and "lever arm" in coarse.event.message
    assert coarse.event.message.rstrip().endswith(coarse.event.message.rstrip().split("\n")[-1])
    assert len(coarse.event.message.splitlines()) > 1  # CasADi's message is kept whole
    assert np.all(np.isfinite(coarse.q)) and np.all(np.isfinite(coarse.u))


@pytest.mark.parametrize("kwargs, name", [(dict(rtol=-1.0), "rtol"), (dict(atol=0.0), "atol")])
def test_tolerances_are_validated(kwargs, name):
    with pytest.raises(ValueError, match=name):
        mm.paper_scenario(t_final=0.1).run(**kwargs)


def test_gains_cannot_change_behind_the_compiled_graphs():
    controller = mm.paper_scenario().controller
    with pytest.raises(ValueError):
        controller.Kp[0] = 1.0


def test_overflowing_inputs_raise_instead_of_returning_nan():
    s = mm.paper_scenario()
    with pytest.raises(mm.NonFiniteResultError, match="non-finite"):
        s.controller.torque(s.q0, s.z0 + 1e200, *s.trajectory(0.0))


def test_rk4_stops_at_the_last_regular_sample_when_a_step_jumps_a_singularity():
    """Weak gains drive θ3 into 0; one fixed RK4 step then leaps 7.6 rad and lands on a regular
    value. The run must stop before that step, name the arm condition, and keep no garbage."""
    scenario = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0, actuator_limits=None)  # the preset's limits
    result = scenario.run(method="rk4", preflight=False)  # stop it earlier (test_limits.py)
    assert result.event.condition == "arm" and "did not resolve" in result.event.message
    assert result.event.time == pytest.approx(result.t[-1] + 1e-3)
    steps = np.abs(np.diff(result.q, axis=0)).max()
    assert steps < 0.1 and np.all(result.q[:, 7] < 0)  # no leap: θ3 still on its branch (−π/2 → 0)
    assert np.abs(result.e - result.closed_form(1.0, 0.1)).max() < 1e-4  # still the decoupled law's errors


@pytest.mark.slow
def test_fast_linear_modes_are_not_mistaken_for_unresolved_steps():
    """Stiff but resolved error dynamics (poles at −500 with dt = 1 ms, RK4 stable) run to the end."""
    result = mm.paper_scenario(Kp=250_000.0, Kd=1000.0, t_final=0.2, actuator_limits=None).run(method="rk4")
    assert result.completed


@pytest.mark.slow
def test_gains_whose_transient_overshoots_out_of_reach_are_refused_up_front():
    """K_p = 1e6, K_d = 1e3 (damping 0.5): the closed-form transient y_d + e(t) leaves the arm's
    reach at about 3 ms (0.529 m > l2 + l3 = 0.5 m from the base) — the paper's "without
    overshoot" condition. Pre-flight refuses it before integrating and warns of the overshoot."""
    scenario = mm.paper_scenario(Kp=1e6, Kd=1e3, t_final=1.0)
    with pytest.warns(mm.OvershootWarning, match="K_d² < 4 K_p"):
        with pytest.raises(mm.UnreachableTargetError) as info:
            scenario.run()
    assert 2.5e-3 < info.value.time < 3.5e-3
    critically_damped = mm.paper_scenario(Kp=1e4, Kd=200.0, t_final=0.5, actuator_limits=None)
    assert critically_damped.run().completed  # no overshoot: the same start is fine (with 2444 N m on tau_R:
    # above the preset's motors, so without their limits)


def test_rk4_step_is_checked_against_the_error_poles():
    scenario = mm.paper_scenario(Kp=1e6, Kd=2000.0, t_final=0.1)  # poles −1000 (double)
    with pytest.raises(ValueError, match=r"dt = 0.01 s is too long for RK4.*dt ≤ 0.00278"):
        scenario.run(method="rk4", dt=0.01)
    np.testing.assert_allclose(mm.error_poles(16.0, 8.0), [[-4.0, -4.0]])
    np.testing.assert_allclose(mm.error_poles([100.0], [20.0]), [[-10.0, -10.0]])
    np.testing.assert_allclose(mm.error_poles(25.0, 6.0), [[-3 + 4j, -3 - 4j]])


def test_gains_whose_poles_overflow_are_refused_with_a_message():
    with pytest.raises(ValueError, match="error poles overflow"):
        mm.paper_scenario(Kp=1e300, Kd=1e300, t_final=0.1).run()
