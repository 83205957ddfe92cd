"""The torque-aware static law (policy on_torque_limit="qp"): limits, KKT conditions by hand, exactness, paths."""
import numpy as np
import pytest
from scipy.optimize import lsq_linear

import mm_casadi as mm
from mm_casadi.control import closed_form_error
from mm_casadi.limited import PRIORITY_RATIO
from tests.conftest import random_state

LIMITS = np.array([60.0, 60.0, 20.0, 20.0, 3.0])  # the optimisation demos' limits [N m, N m, N m, N, N m]


def qp_controller(robot, priority="none", weights=None):
    policy = mm.RegularityPolicy(torque_limits=tuple(LIMITS), on_torque_limit="qp", qp_priority=priority,
                                 qp_weights=weights)
    return mm.DecouplingController(robot, mm.mazur_outputs(robot), 100.0, 100.0, policy)


@pytest.fixture(scope="module")
def plain(robot):
    return mm.DecouplingController(robot, mm.mazur_outputs(robot), 100.0, 100.0)


@pytest.fixture(scope="module")
def limited(robot):
    return qp_controller(robot)


@pytest.fixture(scope="module")
def arm_first(robot):
    return qp_controller(robot, "arm")


@pytest.fixture(scope="module")
def samples(plain):
    """Regular random states and desired samples on scales from 1e-3 to 1 (errors, velocities,
    accelerations), so that the plain law is within the limits at some and beyond them at most."""
    rng = np.random.default_rng(21)
    Q, Z = random_state(rng, plain.robot, 3000)
    margins = plain.outputs.margins(Q)
    keep = np.all([np.abs(margins[c]) > 2 * t for c, t in zip(plain.outputs.condition_names, plain.thresholds)],
                  axis=0)
    Q, Z = Q[keep], Z[keep]
    n = Q.shape[0]
    scale = 10 ** rng.uniform(-3, 0, (n, 1))
    Y = rows(plain.outputs.functions["y"], Q)
    D = np.stack([Y + scale * rng.normal(size=(n, 5)), scale * rng.normal(size=(n, 5)),
                  10 * scale * rng.normal(size=(n, 5))])
    Z = scale * Z
    return Q, Z, D, law_rows(plain, Q, Z, *D)


def rows(f, *args):
    """``f`` on rows of ``args`` (N, ·), the first output as (N, ·)."""
    out = f.map(args[0].shape[0])(*(a.T for a in args))
    return np.asarray(out[0] if isinstance(out, (list, tuple)) else out).T


def law_rows(controller, Q, Z, YD, YD_DOT, YD_DDOT):
    return rows(controller.law, Q, Z, YD, YD_DOT, YD_DDOT)


def zeta_by_hand(controller, Q, Z, U):
    """The outer-loop command the plant realises with ``U``, ``ζ = Φ ż + Φ̇ z`` (forward dynamics),
    and the sensitivity ``K = Φ Q*⁻¹ B*``, from the model's own Functions (not the QP's graph)."""
    robot, f, n = controller.robot, controller.outputs.functions, Q.shape[0]
    Phi = np.asarray(f["Phi"].map(n)(Q.T)).reshape(5, n, 5).transpose(1, 0, 2)
    zdot = np.asarray(robot.dynamics.forward.map(n)(Q.T, Z.T, U.T)[1]).T
    zeta = np.einsum("nij,nj->ni", Phi, zdot) + rows(f["Phi_dot_z"], Q, Z)
    Qs = np.asarray(robot.dynamics.Q_star.map(n)(Q.T)).reshape(5, n, 5).transpose(1, 0, 2)
    Bs = np.asarray(robot.dynamics.B_star.map(n)(Q.T)).reshape(5, n, 5).transpose(1, 0, 2)
    return zeta, Phi @ np.linalg.solve(Qs, Bs)


def zeta_desired(controller, Q, Z, YD, YD_DOT, YD_DDOT):
    """(19) by hand: ``ÿ_d − K_d (Φ z − ẏ_d) − K_p (y − y_d)``."""
    f, n = controller.outputs.functions, Q.shape[0]
    Phi = np.asarray(f["Phi"].map(n)(Q.T)).reshape(5, n, 5).transpose(1, 0, 2)
    y_dot = np.einsum("nij,nj->ni", Phi, Z)
    return YD_DDOT - controller.Kd * (y_dot - YD_DOT) - controller.Kp * (rows(f["y"], Q) - YD)


# ------------------------------------------------------------------ the QP at random states

def test_limits_hold_and_kkt_conditions_hold_where_the_plain_law_exceeds_them(limited, samples):
    Q, Z, D, U_plain = samples
    over = np.any(np.abs(U_plain) > LIMITS, axis=1)
    assert over.sum() >= 1000
    Q, Z, D, U_plain = Q[over], Z[over], D[:, over], U_plain[over]
    U = law_rows(limited, Q, Z, *D)
    assert np.all(np.abs(U) <= LIMITS + 1e-9)
    zeta, K = zeta_by_hand(limited, Q, Z, U)
    zeta_des = zeta_desired(limited, Q, Z, *D)
    # stationarity of ‖ζ(u) − ζ_des‖² (W = I): g = Kᵀ (ζ − ζ_des) is 0 on free actuators, ≤ 0 at an
    # upper limit, ≥ 0 at a lower one
    g = np.einsum("nij,ni->nj", K, zeta - zeta_des)
    scale = np.einsum("nij,nij->n", K, K)[:, None] * np.abs(U - U_plain).max(axis=1, keepdims=True)
    at_upper, at_lower = U >= LIMITS * (1 - 1e-12), U <= -LIMITS * (1 - 1e-12)
    free = ~(at_upper | at_lower)
    wrong = np.where(free, np.abs(g), 0) + np.where(at_upper, np.maximum(g, 0), 0) \
        + np.where(at_lower, np.maximum(-g, 0), 0)
    assert np.all(wrong <= 1e-9 * scale), float((wrong / scale).max())
    assert np.all((at_upper | at_lower).any(axis=1))  # an infeasible ζ_des puts a limit active
    # the optimum beats clipping, which is feasible too
    zeta_clip, _ = zeta_by_hand(limited, Q, Z, np.clip(U_plain, -LIMITS, LIMITS))
    cost = lambda zz: ((zz - zeta_des) ** 2).sum(axis=1)  # noqa: E731
    assert np.all(cost(zeta) <= cost(zeta_clip) * (1 + 1e-9) + 1e-12)
    n_active, converged = (np.asarray(o).ravel() for o in limited.torque_qp.map(Q.shape[0])(Q.T, U_plain.T)[1:3])
    assert np.all(converged == 1)
    np.testing.assert_array_equal(n_active, (at_upper | at_lower).sum(axis=1))


def test_the_plain_law_wherever_it_is_within_the_limits(limited, samples):
    Q, Z, D, U_plain = samples
    inside = np.all(np.abs(U_plain) <= LIMITS, axis=1)
    assert inside.sum() >= 100
    U = law_rows(limited, Q[inside], Z[inside], *D[:, inside])
    np.testing.assert_allclose(U, U_plain[inside], rtol=0, atol=1e-12)
    n_active = np.asarray(limited.torque_qp.map(int(inside.sum()))(Q[inside].T, U_plain[inside].T)[1]).ravel()
    assert np.all(n_active == 0)


def test_arm_first_keeps_the_arm_accelerations_where_the_wheels_alone_saturate(arm_first, plain, samples):
    """Where only wheel torques exceed their limits by a little, the arm's command ζ_r can be kept:
    with arm priority it deviates O(PRIORITY_RATIO²) of the platform's deviation (measured 1e-12 at
    ratio 1e-6, 1e-8 at 1e-4)."""
    Q, Z, D, U_plain = samples
    wheels = (np.abs(U_plain[:, :2]) > LIMITS[:2]).any(axis=1) & (np.abs(U_plain[:, 2:]) < 0.5 * LIMITS[2:]).all(axis=1) \
        & (np.abs(U_plain[:, :2]) < 2 * LIMITS[:2]).all(axis=1)
    assert wheels.sum() >= 5
    Q, Z, D = Q[wheels], Z[wheels], D[:, wheels]
    zeta_des = zeta_desired(plain, Q, Z, *D)
    zeta_arm, _ = zeta_by_hand(plain, Q, Z, law_rows(arm_first, Q, Z, *D))
    deviation = np.abs(zeta_arm - zeta_des)
    arm, platform = deviation[:, 2:].max(axis=1), deviation[:, :2].max(axis=1)
    assert np.all(platform > 0)
    assert np.all(arm <= 100 * PRIORITY_RATIO**2 * platform)  # the cost weighs the platform by ratio²


# ------------------------------------------------------------------ the policy

@pytest.mark.parametrize("kwargs, words", [
    (dict(on_torque_limit="qp"), "needs torque_limits"),
    (dict(on_torque_limit="clip", torque_limits=(1,) * 5), "on_torque_limit must be one of"),
    (dict(on_torque_limit="qp", torque_limits=(1,) * 5, qp_priority="wheels"), "qp_priority must be one of"),
    (dict(on_torque_limit="qp", torque_limits=(1,) * 5, qp_weights=(1, 0, 1, 1, 1)), "qp_weights must be finite"),
])
def test_policy_refuses_bad_qp_settings(kwargs, words):
    with pytest.raises(ValueError, match=words):
        mm.RegularityPolicy(**kwargs)


def test_weights_of_the_wrong_length_are_refused_by_name(robot):
    with pytest.raises(ValueError, match="qp_weights needs 5 values"):
        qp_controller(robot, weights=(1.0, 1.0))


def test_the_extended_law_refuses_qp():
    P = mm.RobotParameters()
    arm = mm.RTRArm(a=0.3, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)
    car = mm.build_model("rtr_car", mm.CarLikePlatform(), arm, P.g, P)
    policy = mm.RegularityPolicy(torque_limits=(1.0,) * car.nz, on_torque_limit="qp")
    with pytest.raises(ValueError, match="static law only"):
        mm.ExtendedController(car, mm.mazur_outputs(car), 24.0, 26.0, 9.0, policy=policy)


def test_torque_applies_the_qp(limited, plain, samples):
    Q, Z, D, U_plain = samples
    k = int(np.argmax(np.any(np.abs(U_plain) > LIMITS, axis=1)))
    u = limited.torque(Q[k], Z[k], D[0, k], D[1, k], D[2, k])
    np.testing.assert_array_equal(u, law_rows(limited, Q[k:k + 1], Z[k:k + 1], *D[:, k:k + 1])[0])
    assert np.all(np.abs(u) <= LIMITS)


# ------------------------------------------------------------------ closed loops through the QP

@pytest.fixture(scope="module")
def paper():
    return mm.paper_scenario()


def run(paper, controller, method, t_final=0.1, **kw):
    return mm.simulate(paper.robot, controller, paper.trajectory, t_final, paper.q0, paper.z0, method=method,
                       dt=1e-3, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("method, kw", [("rk4", {}), ("cvodes", dict(rtol=1e-10, atol=1e-10))])
def test_arm_first_keeps_the_arm_outputs_on_their_closed_form_while_the_wheels_saturate(paper, arm_first, method, kw):
    """The paper's start asks 3.6× the wheel limit: with arm priority the arm outputs (z_p, θ1, θ3)
    follow ë + K_d ė + K_p e = 0 anyway; clipping moves them by ~1e-3."""
    r = run(paper, arm_first, method, **kw)
    assert r.completed
    assert np.all(np.abs(r.u) <= LIMITS + 1e-9)
    assert np.any(np.abs(r.u[:, :2]) >= LIMITS[:2] * (1 - 1e-12))  # the wheels did saturate
    cf = closed_form_error(r.e[0], r.e_dot[0], 100.0, 100.0, r.t)
    assert np.abs(r.e[:, 2:] - cf[:, 2:]).max() < 1e-7
    assert np.abs(r.e[:, :2] - cf[:, :2]).max() > 1e-3  # the platform outputs did not


@pytest.mark.slow
def test_the_sampled_loop_holds_qp_torques_within_the_limits(paper, arm_first):
    r = run(paper, arm_first, "rk4", control_period=2e-3)
    assert r.completed
    assert np.all(np.abs(r.u) <= LIMITS + 1e-9) and np.any(np.abs(r.u[:, :2]) >= LIMITS[:2] * (1 - 1e-12))


@pytest.mark.slow
def test_clipping_breaks_the_arm_outputs_closed_form(paper, robot):
    policy = mm.RegularityPolicy(torque_limits=tuple(LIMITS), on_torque_limit="saturate")
    r = run(paper, mm.DecouplingController(robot, mm.mazur_outputs(robot), 100.0, 100.0, policy), "rk4")
    cf = closed_form_error(r.e[0], r.e_dot[0], 100.0, 100.0, r.t)
    assert np.abs(r.e[:, 2:] - cf[:, 2:]).max() > 1e-4


@pytest.mark.slow
def test_after_the_limits_release_the_errors_follow_the_closed_form(paper, limited):
    r = run(paper, limited, "rk4", t_final=0.2)
    U_plain = law_rows(paper.controller, r.q, r.z, *paper.trajectory(r.t))
    active = np.flatnonzero(np.any(np.abs(U_plain) > LIMITS, axis=1))
    k = active.max() + 1
    assert 0 < k < r.t.size - 50
    cf = closed_form_error(r.e[k], r.e_dot[k], 100.0, 100.0, r.t[k:] - r.t[k])
    assert np.abs(r.e[k:] - cf).max() < 1e-7


# ------------------------------------------------------------------ in C

@pytest.fixture(scope="module")
def compiled_arm_first(arm_first, paper, build_dir):
    return mm.compile_controller(arm_first, paper.trajectory, build_dir=build_dir)


@pytest.mark.slow
def test_c_equals_python_and_dop853_runs_through_the_qp(compiled_arm_first, arm_first, samples, paper):
    Q, Z, D, U_plain = samples
    want = law_rows(arm_first, Q, Z, *D)
    got = compiled_arm_first.torque_batch(Q, Z, *D)
    assert np.all(np.abs(got) <= LIMITS)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    k = int(np.argmax(np.any(np.abs(U_plain) > LIMITS, axis=1)))
    np.testing.assert_array_equal(compiled_arm_first.torque(Q[k], Z[k], *D[:, k]), got[k])
    c = compiled_arm_first.simulate(paper.q0, paper.z0, 0.1, 1e-3, method="dop853", rtol=1e-10, atol=1e-10)
    python = run(paper, arm_first, "cvodes", rtol=1e-10, atol=1e-10)
    assert np.abs(c.e - python.e).max() < 1e-6
    assert np.all(np.abs(c.u) <= LIMITS + 1e-9)


# ------------------------------------------------------------------ scenario files

def test_a_scenario_file_selects_the_qp_and_its_priority():
    from mm_casadi.scenario_file import load_document
    from tests.test_scenario_file import paper_document

    doc = paper_document()
    doc["policy"] = {"torque_limits": LIMITS.tolist(), "on_torque_limit": "qp", "qp_priority": "arm"}
    controller = load_document(doc).scenario.controller
    assert controller.torque_qp is not None and controller.policy.qp_priority == "arm"
    doc["policy"]["qp_priority"] = "wheels"
    with pytest.raises(mm.ScenarioFileError, match="qp_priority"):
        load_document(doc)


@pytest.mark.slow
def test_the_c_api_says_limited_where_the_qp_put_a_limit_active(compiled_arm_first, arm_first, samples, paper):
    """LIMITED (a success: u written) exactly on the rows where the QP's n_active > 0; OK elsewhere;
    the compiled simulations report it beside their result."""
    Q, Z, D, U_plain = samples
    U, limited = compiled_arm_first.torque_batch(Q, Z, *D, return_limited=True)
    n_active = np.asarray(arm_first.torque_qp.map(Q.shape[0])(Q.T, U_plain.T)[1]).ravel()
    np.testing.assert_array_equal(limited, n_active > 0)
    assert limited.sum() >= 1000 and (~limited).sum() >= 100
    k, j = int(np.argmax(limited)), int(np.argmin(limited))
    assert compiled_arm_first.torque_with_status(Q[k], Z[k], *D[:, k])[1] == "LIMITED"
    assert compiled_arm_first.torque_with_status(Q[j], Z[j], *D[:, j])[1] == "OK"
    f = compiled_arm_first.library.functions
    assert f["status_string"](mm.c_api.STATUS["LIMITED"]).decode().startswith("LIMITED: success")
    for method, kw in (("rk4", {}), ("dop853", dict(rtol=1e-8, atol=1e-8))):
        stats = {}
        r = compiled_arm_first.simulate(paper.q0, paper.z0, 0.3, 1e-3, method=method, stats=stats, **kw)
        assert r.completed and stats["limits_active"]  # the paper's start asks 3.6× the wheel limit
        assert np.all(np.abs(r.u) <= LIMITS) and np.any(np.abs(r.u) == LIMITS)
        late = {}  # from 0.3 s on (the limits released before 0.2 s): OK
        r = compiled_arm_first.simulate(r.q[-1], r.z[-1], 0.05, 1e-3, t0=r.t[-1], method=method, stats=late, **kw)
        assert r.completed and not late["limits_active"] and np.all(np.abs(r.u) < LIMITS)


# ------------------------------------------------------------------ the lexicographic (two-stage) solve

@pytest.fixture(scope="module")
def lexicographic(robot):
    def build(priority):
        policy = mm.RegularityPolicy(torque_limits=tuple(LIMITS), on_torque_limit="qp", qp_priority=priority,
                                     qp_solve="lexicographic")
        return mm.DecouplingController(robot, mm.mazur_outputs(robot), 100.0, 100.0, policy)
    return {"arm": build("arm"), "platform": build("platform")}


@pytest.mark.parametrize("priority", ["arm", "platform"])
def test_the_lexicographic_stages_are_optimal_in_their_order(lexicographic, samples, priority):
    """From the definition: stage 1 minimises ‖K_1 (u − u_des)‖ in the box (its KKT conditions by
    hand); stage 2 minimises ‖K_2 (u − u_des)‖ in the box keeping K_1 (u − u_des) (KKT with the
    equality's multipliers fitted on the free actuators); the plain law where it is feasible."""
    controller = lexicographic[priority]
    Q, Z, D, U_plain = samples
    over = np.flatnonzero(np.any(np.abs(U_plain) > LIMITS, axis=1))[:150]
    inside = np.flatnonzero(np.all(np.abs(U_plain) <= LIMITS, axis=1))[:50]
    np.testing.assert_array_equal(law_rows(controller, Q[inside], Z[inside], *D[:, inside]), U_plain[inside])
    Q, Z, D, U_plain = Q[over], Z[over], D[:, over], U_plain[over]
    U = law_rows(controller, Q, Z, *D)
    assert np.all(np.abs(U) <= LIMITS + 1e-9)
    _, K = zeta_by_hand(controller, Q, Z, U)
    first = slice(2, 5) if priority == "arm" else slice(0, 2)
    second = slice(0, 2) if priority == "arm" else slice(2, 5)
    for k in range(U.shape[0]):
        d, K1, K2 = U[k] - U_plain[k], K[k][first], K[k][second]
        upper, lower = U[k] >= LIMITS * (1 - 1e-7), U[k] <= -LIMITS * (1 - 1e-7)  # qpOASES: to ~1e-8
        free = ~(upper | lower)
        scale = np.abs(K[k]).max() ** 2 * np.abs(d).max()
        g1 = K1.T @ (K1 @ d)  # stage 1: 0 on free actuators, ≤ 0 at an upper limit, ≥ 0 at a lower one
        assert np.all(np.abs(g1[free]) <= 1e-6 * scale) and np.all(g1[upper] <= 1e-6 * scale) \
            and np.all(g1[lower] >= -1e-6 * scale), (k, g1)
        # stage 2: some multipliers μ of K_1 d = K_1 d_1 make h = g2 + K_1ᵀ μ 0 on the free actuators,
        # ≤ 0 at an upper limit, ≥ 0 at a lower one: the residual of h_free = 0, h_upper + s = 0,
        # h_lower − s = 0 over μ and s ≥ 0 (a bounded least-squares problem) is 0
        g2 = K2.T @ (K2 @ d)
        sign = np.where(upper, 1.0, np.where(lower, -1.0, 0.0))
        active = np.flatnonzero(sign)
        A = np.hstack([K1.T, np.eye(5)[:, active] * sign[active]])
        bounds = (np.r_[np.full(K1.shape[0], -np.inf), np.zeros(active.size)], np.inf)
        fit = lsq_linear(A, -g2, bounds=bounds, method="bvls")
        assert np.abs(A @ fit.x + g2).max() <= 1e-6 * scale, (k, A @ fit.x + g2)


@pytest.mark.slow
def test_the_lexicographic_arm_first_closed_loop_and_its_refusals(paper, lexicographic, robot):
    r = run(paper, lexicographic["arm"], "rk4")
    assert r.completed and np.all(np.abs(r.u) <= LIMITS + 1e-9)
    assert np.any(np.abs(r.u[:, :2]) >= LIMITS[:2] * (1 - 1e-12))  # the wheels saturate
    cf = closed_form_error(r.e[0], r.e_dot[0], 100.0, 100.0, r.t)
    assert np.abs(r.e[:, 2:] - cf[:, 2:]).max() < 1e-7
    c = run(paper, lexicographic["arm"], "cvodes", t_final=0.05, rtol=1e-10, atol=1e-10)  # through the solver stage
    assert c.completed and np.all(np.abs(c.u) <= LIMITS + 1e-9)
    cf = closed_form_error(c.e[0], c.e_dot[0], 100.0, 100.0, c.t)
    assert np.abs(c.e[:, 2:] - cf[:, 2:]).max() < 1e-9  # measured 2.5e-13
    assert np.abs(c.e - r.e[:c.t.size]).max() < 1e-5  # RK4 at 1 ms: 8e-7
    with pytest.raises(ValueError, match="not one SX graph"):
        mm.compile_controller(lexicographic["arm"], paper.trajectory)
    with pytest.raises(ValueError, match="weighted QP"):
        mm.IntegralController(robot, mm.mazur_outputs(robot), 100.0, 100.0, 300.0,
                              policy=lexicographic["arm"].policy)
    with pytest.raises(ValueError, match="needs qp_priority"):
        mm.RegularityPolicy(torque_limits=tuple(LIMITS), on_torque_limit="qp", qp_solve="lexicographic")


@pytest.mark.slow
def test_integral_action_with_the_qp_in_c(paper, robot, build_dir):
    """The integral law with the weighted QP compiled (its state ξ in the C loop): the compiled RK4 run
    equals Python's, within the limits, and reports them active."""
    policy = mm.RegularityPolicy(torque_limits=tuple(LIMITS), on_torque_limit="qp", qp_priority="arm")
    law = mm.IntegralController(robot, mm.mazur_outputs(robot), 100.0, 100.0, 300.0, policy=policy)
    cc = mm.compile_controller(law, paper.trajectory, build_dir=build_dir)
    stats = {}
    c = cc.simulate(paper.q0, paper.z0, 0.1, 1e-3, stats=stats)
    python = run(paper, law, "rk4")
    assert c.completed and stats["limits_active"]
    assert np.all(np.abs(c.u) <= LIMITS) and np.any(np.abs(c.u[:, :2]) == LIMITS[:2])
    np.testing.assert_allclose(c.e, python.e, rtol=0, atol=1e-9)
