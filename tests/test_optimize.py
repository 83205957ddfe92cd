"""mm_casadi.optimize: every claim measured outside the NLP (closed forms, simulation)."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import optimize as opt


@pytest.fixture(scope="module")
def outputs(robot):
    return mm.mazur_outputs(robot)


def _start_on(outputs, trajectory, theta0=0.0, branch=0):
    q0 = opt.start_configurations(outputs, trajectory(0.0)[0], {"theta": theta0})[branch]
    z0 = np.linalg.solve(np.asarray(outputs.functions["Phi"](q0)), trajectory(0.0)[1])
    return q0, z0


def test_start_configurations_are_the_closed_form_ik_branches(robot, outputs):
    y0 = np.array([0.1, 0.2, 0.5, -0.3, 0.05])
    Q = opt.start_configurations(outputs, y0, {"theta": 0.4})
    closed = np.array([robot.arm.inverse_kinematics(y0[2:], b)[0] for b in (-1, 1)])
    np.testing.assert_allclose(np.sort(Q[:, 5:], axis=0), np.sort(closed, axis=0), atol=1e-9)
    assert np.all(Q[:, 2] == 0.4) and np.all(Q[:, 3:5] == 0)  # heading pinned, wheels at 0
    c, s = np.cos(0.4), np.sin(0.4)
    xy = y0[:2] - np.array([[c, -s], [s, c]]) @ y0[2:4]  # platform origin by hand
    np.testing.assert_allclose(Q[:, :2], np.tile(xy, (2, 1)), atol=1e-9)


def test_unreachable_start_names_the_outputs_and_the_reach(outputs):
    with pytest.raises(mm.UnreachableStartError) as info:
        opt.start_configurations(outputs, [0, 0, 0.9, -0.3, 0.0], {"theta": 0.0})
    err = info.value
    assert isinstance(err, mm.UnreachableTargetError) and "x_p, y_p, z_p" in str(err)
    # the reach of the RTR arm is the disc of radius l2 + l3 = 0.5 m about its base (0.2, 0)
    d = np.hypot(0.9 - 0.2, 0.3)
    assert err.distance == pytest.approx(d - 0.5, abs=1e-6)
    np.testing.assert_allclose(err.closest[:2], [0.2, 0] + 0.5 * np.array([0.7, -0.3]) / d, atol=1e-6)


def test_perfect_tracking_rate_is_the_headings_zero_dynamics(robot, outputs):
    tracking = opt.PerfectTracking(outputs)
    traj = mm.paper_trajectory()
    heading = mm.regularity.zero_dynamics(outputs, traj, 2.0, theta0=0.3, dt=0.1)
    Q = tracking.integrate(traj, heading.q[0], heading.t, 4)
    np.testing.assert_allclose(Q[:, 2], heading.theta, atol=1e-6)
    rates = [float(tracking.rates(Q[k], traj(heading.t[k])[1])[1]) for k in range(len(Q))]
    np.testing.assert_allclose(rates, heading.dtheta_dot_dtheta, atol=1e-6)


def test_perfect_tracking_inputs_are_what_the_controller_applies(robot, outputs):
    traj = mm.paper_trajectory()
    q0, z0 = _start_on(outputs, traj, 0.0)
    result = mm.simulate(robot, mm.DecouplingController(robot, outputs, 100, 100), traj, 1.0, q0, z0,
                         dt=0.05)
    tracking = opt.PerfectTracking(outputs)
    _, yd_dot, yd_ddot = traj(result.t)
    U = np.asarray(tracking.inputs.map(result.t.size)(result.q.T, yd_dot.T, yd_ddot.T)[2]).T
    np.testing.assert_allclose(U, result.u, atol=1e-6)


def test_cubic_spline_reproduces_a_cubic_and_its_derivatives():
    spline = opt.CubicSpline(3.0, 5)
    t = np.linspace(0, 3, 31)
    C = spline.fit(t, (t**3 - 2 * t)[:, None])
    B, dB, ddB = spline.matrices(np.array([0.3, 1.7, 2.9]))
    s = np.array([0.3, 1.7, 2.9])
    np.testing.assert_allclose((B @ C).ravel(), s**3 - 2 * s, atol=1e-10)
    np.testing.assert_allclose((dB @ C).ravel(), 3 * s**2 - 2, atol=1e-9)
    np.testing.assert_allclose((ddB @ C).ravel(), 6 * s, atol=1e-8)
    np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-12)  # partition of unity


@pytest.mark.slow
@pytest.mark.parametrize("name, grid", [("backward", {"nodes": 20, "knots": 8}),  # coarser grids than the demos' 40/16
                                        ("u_turn", {"nodes": 20, "knots": 8}),
                                        ("paper_a_minus", {"nodes": 24, "knots": 10})])
def test_plan_is_regular_in_simulation_where_the_naive_reference_stops(name, grid):
    robot, task = opt.demo(name)
    outputs = mm.mazur_outputs(robot)
    controller = mm.DecouplingController(robot, outputs, 100, 100)
    naive = task.naive()
    if task.naive_q0 is None:
        q0, z0 = _start_on(outputs, naive, 0.0)
    else:
        q0, z0 = task.naive_q0, np.zeros(robot.nz)
    with pytest.raises((mm.SingularConfigurationError, mm.UnreachableTargetError)):
        mm.simulate(robot, controller, naive, task.t_final, q0, z0)  # the pre-flight refuses it
    assert not mm.simulate(robot, controller, naive, task.t_final, q0, z0, preflight=False).completed

    plan = opt.plan_free_outputs(outputs, task, opt.EPSILON, u_max=opt.TORQUE_LIMITS, **grid)
    result = mm.simulate(robot, controller, plan.trajectory, task.t_final, plan.q0, plan.z0)
    assert result.completed
    margins = outputs.margins(result.q)  # the policy's margins [m] along the simulated motion
    assert np.abs(margins["platform"]).min() >= opt.EPSILON[0]
    assert np.abs(margins["arm"]).min() >= opt.EPSILON[1]
    # exact tracking of the world task from an error-free start: the closed form is e = 0
    np.testing.assert_allclose(result.e, result.closed_form(100, 100), atol=1e-8)
    np.testing.assert_allclose(result.y[:, :2], task.world(result.t)[0], atol=1e-8)
    assert np.all(np.abs(result.u) <= opt.TORQUE_LIMITS * (1 + 1e-3))


def test_error_response_is_the_closed_form_including_critical_damping():
    t = np.linspace(0, 2, 9)
    for lam1, lam2 in ((2.0, 7.0), (3.0, 3.0), (3.0, 3.0 + 1e-9)):
        ours = [float(opt.error_response(0.3, -1.2, lam1, lam2, s)) for s in t]
        ref = mm.closed_form_error([0.3], [-1.2], lam1 * lam2, lam1 + lam2, t)[:, 0]
        np.testing.assert_allclose(ours, ref, atol=1e-9)


def test_error_response_rates_solve_the_error_dynamics_from_the_start():
    """``rates=True``: ``(e, ė, ë)`` in closed form satisfy ``ë + K_d ė + K_p e = 0``, start at
    ``(e0, ė0)``, and are the derivatives of ``e`` (central differences)."""
    t, h = np.linspace(0, 2, 9), 1e-5
    for lam1, lam2 in ((2.0, 7.0), (3.0, 3.0), (3.0, 3.0 + 1e-9)):
        e, e_dot, e_ddot = (np.array([float(v) for v in vals]) for vals in zip(
            *[opt.error_response(0.3, -1.2, lam1, lam2, s, rates=True) for s in t]))
        np.testing.assert_allclose(e_ddot + (lam1 + lam2) * e_dot + lam1 * lam2 * e, 0, atol=1e-12)
        assert (e[0], e_dot[0]) == pytest.approx((0.3, -1.2), abs=1e-15)
        difference = lambda k, s: (float(opt.error_response(0.3, -1.2, lam1, lam2, s + h, rates=True)[k])  # noqa: E731
                                   - float(opt.error_response(0.3, -1.2, lam1, lam2, s - h, rates=True)[k])) / (2 * h)
        np.testing.assert_allclose(e_dot[1:], [difference(0, s) for s in t[1:]], atol=1e-8)
        np.testing.assert_allclose(e_ddot[1:], [difference(1, s) for s in t[1:]], atol=1e-7)


def test_error_response_hessian_in_the_roots_is_exact_near_critical_damping():
    """IPOPT differentiates ``e`` twice in ``(λ1, λ2)``; near ``λ1 = λ2`` the quotient
    ``(1 − e^{−x})/x`` cancels in its derivatives (a switch to its series at ``|x| < 1e-6`` was off
    by 8x at ``x = 2e-6`` and 1 % at ``2e-5``). Truth: central differences of the closed form in
    60-digit decimals."""
    from decimal import Decimal, localcontext

    import casadi as ca

    def e_decimal(l1, l2, t, e0=Decimal("0.3"), e_dot0=Decimal("-1.2")):
        x = (l2 - l1) * t
        return e0 * (-l2 * t).exp() + (e_dot0 + l2 * e0) * t * (-l1 * t).exp() * (1 - (-x).exp()) / x

    lam = ca.SX.sym("lam", 2)
    hessian = ca.Function("H", [lam], [ca.hessian(opt.error_response(0.3, -1.2, lam[0], lam[1], 0.4), lam)[0]])
    h = Decimal("1e-15")
    with localcontext() as context:
        context.prec = 60
        for x in (2e-6, 2e-5, 1e-3, 0.049, 0.051, 0.3, 2.0):  # x = (λ2 − λ1) t, both sides of the switch
            at = [Decimal(3.0), Decimal(3.0 + x / 0.4)]
            reference = np.zeros((2, 2))
            for i in range(2):
                for j in range(2):
                    def f(di, dj, i=i, j=j):
                        p = list(at)
                        p[i] += di
                        p[j] += dj
                        return e_decimal(p[0], p[1], Decimal(0.4))
                    reference[i, j] = float((f(h, h) - f(h, -h) - f(-h, h) + f(-h, -h)) / (4 * h * h))
            np.testing.assert_allclose(np.asarray(hessian([float(a) for a in at])), reference, rtol=0, atol=1e-14)


def _transient(compiled, scenario, Kp, Kd, t_final=4.0, tol=1e-3):
    """Simulated (the paper's law in C with these gains, DOP853): completed, overshoot per output,
    settling time (|e_i| <= tol after it), peak |u|/u_max."""
    r = compiled.with_parameters(Kp=Kp, Kd=Kd).simulate(scenario.q0, scenario.z0, t_final, dt=1e-3,
                                                        method="dop853", rtol=1e-12, atol=1e-12)
    e0, ny = r.e[0], r.e.shape[1]
    overshoot = [bool(np.any(np.sign(e0[i]) * r.e[:, i] < -1e-9)) for i in range(ny) if e0[i] != 0]
    late = np.abs(r.e) > tol
    settle = max((r.t[min(np.nonzero(late[:, i])[0][-1] + 1, r.t.size - 1)] if late[:, i].any() else 0.0)
                 for i in range(ny))
    return r.completed, any(overshoot), settle, (np.abs(r.u) / opt.TORQUE_LIMITS).max()


@pytest.mark.slow
def test_chosen_gains_meet_the_limits_without_overshoot_and_beat_uniform_critical_damping(paper, compiled):
    scenario, outputs = paper, paper.controller.outputs
    # 40 nodes (60 by default): the same claims, measured peak |u|/u_max 0.964, settling to 1e-3 s
    gains = opt.choose_gains(outputs, scenario.trajectory, scenario.q0, scenario.z0, opt.TORQUE_LIMITS, nodes=40)
    completed, overshoot, settle, peak = _transient(compiled, scenario, gains.Kp, gains.Kd)
    assert completed and not overshoot and peak <= 1.0
    # the fastest uniform K_p = k², K_d = 2k meeting the same limits in simulation (bisection)
    meets = lambda k: (lambda r: r[0] and r[3] <= 1.0)(_transient(compiled, scenario, k * k, 2 * k))  # noqa: E731
    lo, hi = 2.0, 10.0
    assert meets(lo) and not meets(hi)
    while hi - lo > 0.02:
        lo, hi = ((lo + hi) / 2, hi) if meets((lo + hi) / 2) else (lo, (lo + hi) / 2)
    baseline = _transient(compiled, scenario, lo * lo, 2 * lo)[2]
    assert settle <= baseline
    assert settle == pytest.approx(gains.settling_time, abs=0.01)  # the plan's own figure holds


@pytest.mark.slow
def test_chosen_start_beats_every_enumerated_branch_and_heading(robot, outputs, compiled, monkeypatch):
    import casadi as ca

    set_ups, solver = [], ca.Opti.solver
    monkeypatch.setattr(ca.Opti, "solver", lambda self, *a: set_ups.append(a[0]) or solver(self, *a))
    traj, t_final, wheels = mm.paper_trajectory(), 3.0, [0, 1]
    choice = opt.choose_start(outputs, traj, t_final, opt.TORQUE_LIMITS, actuators=wheels)
    assert len(choice.tried) == 4 and set_ups == ["ipopt"]  # two branches × two headings, one NLP
    np.testing.assert_allclose(outputs.functions["y"](choice.q0).full().ravel(), traj(0.0)[0], atol=1e-9)

    def peak(q0):  # the criterion measured in simulation from an error-free start: the paper's law
        z0 = np.linalg.solve(np.asarray(outputs.functions["Phi"](q0)), traj(0.0)[1])  # (K = 100) in C
        r = compiled.simulate(q0, z0, t_final, dt=1e-2, method="dop853", rtol=1e-12, atol=1e-12)
        assert r.completed and np.abs(r.e).max() < 1e-8
        return (np.abs(r.u[:, wheels]) / opt.TORQUE_LIMITS[wheels]).max()

    chosen = peak(choice.q0)
    assert chosen == pytest.approx(choice.peak, rel=1e-3)
    alternatives = [peak(q) for theta in np.linspace(-np.pi, np.pi, 24, endpoint=False)
                    for q in opt.start_configurations(outputs, traj(0.0)[0], {"theta": theta})]
    assert len(alternatives) == 48  # two branches at every heading
    assert chosen <= min(alternatives) * (1 + 1e-6)
    assert max(alternatives) > 1.5 * chosen  # the choice matters


@pytest.mark.slow
def test_ipopt_failure_raises_with_the_status(outputs, monkeypatch, capsys):
    monkeypatch.setitem(opt.IPOPT_OPTIONS, "max_iter", 150)  # fail fast: the task is infeasible
    task = opt.backward_task(t_final=2.0)
    weak = opt.TORQUE_LIMITS * [1, 1, 1, 0.5, 1]  # 10 N cannot hold the arm's 14.7 N weight
    with pytest.raises(mm.OptimizationError) as info:
        opt.plan_free_outputs(outputs, task, opt.EPSILON, u_max=weak, nodes=8, knots=4,
                              fixed={"theta": 0.0})
    assert "IPOPT" not in capsys.readouterr().err  # the library is silent unless asked (progress=True)
    err = info.value
    assert err.problem == "plan" and err.status != "Solve_Succeeded" and err.status in str(err)
    assert err.status in ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility",
                          "Maximum_Iterations_Exceeded")  # IPOPT's own return codes
    assert isinstance(err, mm.MMCasadiError)


@pytest.mark.slow
def test_design_maximises_the_soft_min_of_the_closed_form_margins():
    P = mm.RobotParameters()
    t = np.linspace(0, np.pi, 41)
    targets = np.c_[np.full_like(t, 0.5), -0.3 * np.cos(2 * t), np.zeros_like(t)]
    robot = mm.paper_robot()
    design = opt.choose_design(lambda a: mm.paper_robot(a=a), mm.mazur_outputs(robot), (0.0, 0.45),
                               targets, scale=opt.EPSILON)

    def soft(a, kappa=20.0):  # the paper's closed forms along the task, no IK solver
        rho = np.hypot(targets[:, 0] - a, targets[:, 1])
        cos3 = (rho - P.l2) / P.l3
        lever = np.sqrt(P.l3 * np.sqrt(1 - cos3**2) * rho)  # √|det Φ_r| [m]
        axle = targets[:, 0]  # x_p = −(b/2) det Φ_m [m]
        v = np.r_[axle / opt.EPSILON[0], lever / opt.EPSILON[1]]
        return v.min() - np.log(np.exp(-kappa * (v - v.min())).sum()) / kappa

    grid = np.linspace(0.12, 0.26, 141)
    values = np.array([soft(a) for a in grid])
    assert soft(design.value) >= values.max() - 1e-9
    assert abs(design.value - grid[values.argmax()]) <= grid[1] - grid[0]
    assert design.objective == pytest.approx(soft(design.value), abs=1e-9)
    h = 1e-3
    curvature = (soft(design.value + h) - 2 * soft(design.value) + soft(design.value - h)) / h**2
    assert design.curvature == pytest.approx(curvature, rel=2e-2)
    assert abs(design.gradient) < 1e-6 and design.measure(design.value) == pytest.approx(design.objective)


def test_design_rejects_a_parameter_that_enters_phi_nonlinearly(robot):
    with pytest.raises(ValueError, match="affinely"):
        opt.choose_design(lambda b: mm.paper_robot(b=b), mm.mazur_outputs(robot), (0.15, 0.25),
                          [[0.5, 0.0, 0.0]])


@pytest.mark.slow
def test_cli_plan_writes_the_plan_and_its_figure(tmp_path, capsys):
    import json

    from mm_casadi.cli import main

    # a coarser plan than the demo's (20 nodes, 8 spline intervals): the same claims, a quarter of the work
    assert main(["plan", "--out", str(tmp_path), "--task", "u_turn", "--nodes", "20", "--knots", "8"]) == 0
    summary = json.loads((tmp_path / "plan_u_turn.json").read_text())
    assert summary["planned_completed"] and summary["naive_event"]["condition"] == "platform"
    assert summary["planned_min_platform_margin"] >= opt.EPSILON[0]
    assert summary["planned_min_arm_margin"] >= opt.EPSILON[1]
    data = np.genfromtxt(tmp_path / "plan_u_turn.csv", delimiter=",", names=True)
    np.testing.assert_allclose(np.c_[data["yd1"], data["yd2"]], opt.u_turn_task().world(data["t"])[0],
                               atol=1e-12)  # the world task is kept exactly
    assert [f"yd{k}" for k in range(1, 6)] == [n for n in data.dtype.names if n.startswith("yd") and "dot" not in n]
    assert set(data.dtype.names) & set(mm.paper_scenario(t_final=0.01).run(method="rk4").csv_header()) >= {
        "t", "yd1", "yd5"}  # the same names as trajectory.csv's
    assert (tmp_path / "plan_u_turn.png").stat().st_size > 10_000
    captured = capsys.readouterr()
    out = captured.out
    assert out.index("u_turn (1/1): planning") < out.index("u_turn: naive stops")  # announced before the work
    assert "plan u_turn, branch 1/2" in captured.err and "IPOPT iterations" in captured.err  # progress


@pytest.mark.slow
def test_gains_for_an_output_on_target_with_a_rate_error_settle_past_its_peak(outputs):
    """The paper's start with ``θ̇2(0) ≠ 0``: ``z_p`` starts exactly on target (``e0 = 0``) with a
    rate error (raw CasADi "You passed a constant to subject_to" before). ``e(T)² ≤ tol²`` alone
    holds at ``T = 0`` for it; the planned settling time must be one after which every
    closed-form error stays within ``tol`` for good."""
    scenario, tol = mm.paper_scenario(), 1e-3
    traj, q0, z0 = scenario.trajectory, scenario.q0, scenario.z0.copy()
    z0[3] = 0.2  # θ̇2(0) [m/s]
    e0 = outputs.functions["y"](q0).full().ravel() - traj(0.0)[0]
    e_dot0 = outputs.functions["Phi"](q0).full() @ z0 - traj(0.0)[1]
    assert e0[4] == 0 and e_dot0[4] == pytest.approx(0.2)
    gains = opt.choose_gains(outputs, traj, q0, z0, opt.TORQUE_LIMITS, tol=tol, nodes=40)
    e = mm.closed_form_error(e0, e_dot0, gains.Kp, gains.Kd, gains.settling_time + np.linspace(0.0, 4.0, 2001))
    assert gains.settling_time > 0 and np.abs(e).max() <= tol * (1 + 1e-6)  # measured 5e-8 over (1 % as e² ≤ tol²)
    peak = np.abs(mm.closed_form_error(e0, e_dot0, gains.Kp, gains.Kd, np.linspace(0, 4, 4001))[:, 4]).max()
    assert peak > tol  # z_p's rate error does leave the band: its settling is not trivial


@pytest.mark.slow
@pytest.mark.parametrize("rounding", [0.0, 1e-15])
def test_gains_from_an_error_free_start_keep_the_guess_and_settle_at_once(outputs, rounding):
    """``y_d`` through the start's own ``y(q0)`` and ``ẏ(q0, z0)``: ``e0 = ė0 = 0`` exactly, or to
    the rounding an inverse-kinematics start leaves (1e-15), so no output has gains to choose
    (they keep ``guess``) and the planned settling time is 0."""
    import casadi as ca

    scenario = mm.paper_scenario()
    y0 = outputs.functions["y"](scenario.q0).full().ravel() + rounding * np.array([1, -1, 1, -1, 1])
    y_dot0 = (outputs.functions["Phi"](scenario.q0).full() @ scenario.z0).ravel() - rounding
    t = ca.SX.sym("t")
    traj = mm.DesiredTrajectory(t, ca.DM(y0) + ca.DM(y_dot0) * t, "straight")
    gains = opt.choose_gains(outputs, traj, scenario.q0, scenario.z0, opt.TORQUE_LIMITS, nodes=8, guess=3.0)
    np.testing.assert_allclose(gains.Kp, 9.0)
    np.testing.assert_allclose(gains.Kd, 6.0)
    assert gains.settling_time == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("e0, e_dot0", [(5e-4, 0.2), (-5e-4, -0.2), (0.0, 0.2), (0.3, -1.2), (-8e-4, 0.005)])
def test_settling_conditions_hold_exactly_where_the_closed_form_stays_in_the_band(e0, e_dot0):
    """Where :func:`settling_conditions` hold at ``T``, the closed form ``ë + K_d ė + K_p e = 0``
    stays within ``tol`` for every later time; at ``T = 0`` they fail for an error that starts
    inside the band and first leaves it (``e0 ė0 > 0``, or ``e0 = 0``): the band alone admits it."""
    tol, Kp, Kd = 1e-3, 64.0, 16.0  # λ1 = λ2 = 8
    assert e0 * e_dot0 + 8.0 * e0**2 >= 0  # no overshoot from these starts (choose_gains' constraint)
    t = np.linspace(0.0, 3.0, 3001)
    e = mm.closed_form_error([e0], [e_dot0], Kp, Kd, t)[:, 0]
    e_dot = np.gradient(e, t)
    e_dot[0] = e_dot0
    holds = np.array([all(lhs <= rhs for lhs, rhs in opt.settling_conditions(a, b, e0, e_dot0, tol))
                      for a, b in zip(e, e_dot)])
    in_band_for_good = np.flip(np.logical_and.accumulate(np.flip(np.abs(e) <= tol)))
    assert np.all(in_band_for_good[holds])  # sufficient: settled for good where they hold
    assert holds[-1] and holds[in_band_for_good].mean() > 0.99  # and hardly stricter than that
    band_alone = abs(e0) <= tol  # e(0)² ≤ tol²: settled at T = 0 by the band alone
    assert holds[0] == (band_alone and e0 * e_dot0 < 0)
    if band_alone and not holds[0]:
        assert np.abs(e).max() > tol  # rightly: the error does leave the band later


@pytest.mark.slow
def test_chosen_gains_keep_the_margin_bound_epsilon_along_the_simulated_transient(outputs):
    """With ε = 1 mm the paper's start dips the arm margin to 0.220 m (at t ≈ 0.1 s) from 0.245 m;
    a bound of 0.232 m binds, and the simulated run with the gains chosen under it keeps it
    (between the collocation nodes to 0.1 %)."""
    scenario, bound = mm.paper_scenario(), 0.232
    gains = opt.choose_gains(outputs, scenario.trajectory, scenario.q0, scenario.z0, opt.TORQUE_LIMITS,
                             epsilon=[1e-3, bound], nodes=40)  # simulated: 4e-5 below the bound (30 nodes: 1.3e-3)
    controller = mm.DecouplingController(outputs.robot, outputs, gains.Kp, gains.Kd)
    run = mm.simulate(outputs.robot, controller, scenario.trajectory, 4.0, scenario.q0, scenario.z0)
    arm = np.abs(outputs.margins(run.q)["arm"])
    assert run.completed and arm.min() >= bound * (1 - 1e-3)
    assert arm[0] > bound and arm.min() < bound * (1 + 1e-3)  # the bound is what holds the dip


@pytest.mark.slow
def test_cli_plans_the_task_of_a_scenario_file_on_its_own_robot(tmp_path, capsys, monkeypatch):
    """``mm-casadi plan --scenario``: the elbow-arm gallery robot (DH rows in the file), its y1_d
    kept, its y2_d replanned, the start on the plan; refusals name what is wrong. Its four
    inverse-kinematics branches share one NLP: IPOPT is set up once (each set-up rebuilt the
    expanded derivatives, 20 -> 8 s for this plan)."""
    import json
    from pathlib import Path

    import casadi as ca

    from mm_casadi.cli import main
    from mm_casadi.scenario_file import load_scenario

    set_ups, solver = [], ca.Opti.solver
    monkeypatch.setattr(ca.Opti, "solver", lambda self, *a: set_ups.append(a[0]) or solver(self, *a))
    path = Path(__file__).resolve().parent.parent / "examples" / "rrr_unicycle.toml"
    short = ["--t-final", "2", "--nodes", "10", "--knots", "4"]
    assert main(["plan", "--scenario", str(path), "--out", str(tmp_path), *short]) == 0
    assert "rrr_unicycle (1/1): planning" in capsys.readouterr().out
    assert set_ups == ["ipopt"]  # one set-up for the four branches
    scenario = load_scenario(path).scenario  # the file's own task, read here
    outputs = scenario.controller.outputs
    thresholds = [scenario.controller.threshold(c) for c in outputs.condition_names]  # platform, arm
    data = np.genfromtxt(tmp_path / "plan_rrr_unicycle.csv", delimiter=",", names=True)
    assert data["t"][-1] == pytest.approx(2.0)
    yd = scenario.trajectory(data["t"])[0]
    np.testing.assert_allclose(np.c_[data["yd1"], data["yd2"]], yd[:, :2], atol=1e-12)  # the world task
    summary = json.loads((tmp_path / "plan_rrr_unicycle.json").read_text())
    q0 = np.array(summary["q0"])
    y0 = outputs.functions["y"](q0).full().ravel()  # the start is on the plan's y_d(0)
    np.testing.assert_allclose(y0, [data[f"yd{k}"][0] for k in range(1, 6)], atol=1e-9)
    assert summary["epsilon"] == dict(zip(outputs.condition_names, thresholds))  # the file's thresholds
    assert summary["planned_completed"] and summary["planned_max_abs_error"] < 1e-8
    assert summary["planned_min_platform_margin"] >= thresholds[0]
    assert summary["planned_min_arm_margin"] >= thresholds[1]
    assert (tmp_path / "plan_rrr_unicycle.png").stat().st_size > 10_000

    assert main(["plan", "--scenario", str(path), "--task", "u_turn", "--out", str(tmp_path)]) == 2
    assert "with --scenario the scenario's own task is planned" in capsys.readouterr().err
    omni = path.parent / "omni.toml"  # no zero dynamics: nothing for the planner to steer
    assert main(["plan", "--scenario", str(omni), "--out", str(tmp_path), *short]) == 2
    assert "perfect tracking leaves 0 internal coordinates" in capsys.readouterr().err
