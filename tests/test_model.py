"""Model: constraints, Properties 1–2, energy, holding torques, inertia vs an independent closed form."""
import re

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from conftest import random_state
from reference import hand_kinetic_energy, reduced_coriolis_vector


def num(x):
    return np.array(x, dtype=float)


def test_constraints_annihilate_kinematics(robot, rng):
    for _ in range(50):
        q, _ = random_state(rng, robot)
        A, G = num(robot.dynamics.A(q)), num(robot.dynamics.G(q))
        assert A.shape == (3, 8) and G.shape == (8, 5)
        np.testing.assert_allclose(A @ G, 0, atol=1e-14)
        assert np.linalg.matrix_rank(A) == 3 and np.linalg.matrix_rank(G) == 5


@pytest.mark.parametrize("overrides", [{}, {"a": -0.1, "m3": 2.0, "b": 0.35}])
def test_inertia_matches_hand_derived_kinetic_energy(rng, overrides):
    robot = mm.paper_robot(**overrides)
    for _ in range(30):
        q, _ = random_state(rng, robot)
        qd = rng.normal(size=8)
        M = num(robot.dynamics.M(q))
        np.testing.assert_allclose(0.5 * qd @ M @ qd, hand_kinetic_energy(q, qd, robot.params),
                                   rtol=1e-12)


def test_property_1_Q_star_symmetric_positive_definite(robot, rng):
    for _ in range(100):
        q, _ = random_state(rng, robot)
        Q = num(robot.dynamics.Q_star(q))
        np.testing.assert_allclose(Q, Q.T, atol=1e-13)
        assert np.linalg.eigvalsh(Q).min() > 1e-4


def dQ_star_dt(robot, q, z, h=1e-6):
    """Central finite difference of Q* along q̇ = G(q) z (independent of the SX derivative)."""
    qdot = num(robot.dynamics.G(q)) @ z
    return (num(robot.dynamics.Q_star(q + h * qdot)) - num(robot.dynamics.Q_star(q - h * qdot))) / (2 * h)


def test_reduced_coriolis_vector_equals_lagrange_from_the_hand_typed_energy(robot, rng):
    """C*(q, z) z against the velocity terms of Lagrange's equations of the hand-typed kinetic
    energy, projected with G (finite differences only): fails for any wrong C* z, including
    C* + W with W skew, which keeps Property 2. Measured: 2.2e-9 where |C* z| reaches 386."""
    G = lambda q: num(robot.dynamics.G(q))  # noqa: E731
    for _ in range(30):
        q, z = random_state(rng, robot)
        reference = reduced_coriolis_vector(q, z, G, robot.params)
        C = num(robot.dynamics.C_star(q, z))
        np.testing.assert_allclose(C @ z, reference, rtol=0, atol=1e-8)
        W = rng.normal(size=(5, 5))
        assert np.abs((C + W - W.T) @ z - reference).max() > 1e-3  # the check can fail


def test_property_2_holds_for_the_packages_C_star_without_correction(robot, rng):
    """dQ*/dt (finite differences) − 2 C* is skew-symmetric for the Christoffel C* itself;
    a C* with another symmetric part fails. Measured |S + Sᵀ| ≤ 1.2e-8."""
    for _ in range(30):
        q, z = random_state(rng, robot)
        C = num(robot.dynamics.C_star(q, z))
        S = dQ_star_dt(robot, q, z) - 2 * C
        np.testing.assert_allclose(S + S.T, 0, atol=5e-8)
        wrong = dQ_star_dt(robot, q, z) - 2 * (C + rng.normal(size=(5, 5)))
        assert np.abs(wrong + wrong.T).max() > 1e-2


def test_christoffel_factorisation_needs_no_correction(robot, rng):
    for _ in range(30):
        q, z = random_state(rng, robot)
        np.testing.assert_allclose(num(robot.dynamics.C_K(q, z)), 0, atol=1e-12)


def printed_eq6_C_star(robot, factorisation):
    """C* assembled block by block as eq. (6) prints it (arm rows: C21 G, no Q21 Ġ)."""
    q, z, n, m = robot.q, robot.z, robot.n_platform, 2
    G = robot.G_f[:n, :m]
    qdot = ca.mtimes(robot.G_f, z)
    C = ca.substitute(mm.coriolis_matrix(robot.expr.M, q, robot.expr.qdot, factorisation),
                      robot.expr.qdot, qdot)
    M, G_dot = robot.expr.M, robot.expr.G_f_dot[:n, :m]
    top = ca.horzcat(ca.mtimes(G.T, ca.mtimes(C[:n, :n], G) + ca.mtimes(M[:n, :n], G_dot)),
                     ca.mtimes(G.T, C[:n, n:]))
    bottom = ca.horzcat(ca.mtimes(C[n:, :n], G), C[n:, n:])
    return ca.vertcat(top, bottom), qdot


@pytest.mark.parametrize("factorisation", ["christoffel", "jacobian"])
def test_printed_eq6_misses_a_term_and_breaks_skew_symmetry(robot, rng, factorisation):
    """The printed C* misses Q21 Ġ η (against the Lagrange reference) and breaks (8); its
    correction C_K is ½ dQ*/dt − ½ (C* + C*ᵀ) with dQ*/dt by finite differences (this checks
    correction_C_K's derivative, measured to 2.8e-9; that C* + C_K then satisfies (8) is its
    definition, not a finding)."""
    C_printed, qdot = printed_eq6_C_star(robot, factorisation)
    C_K = mm.correction_C_K(robot.expr.Q_star, C_printed, robot.q, qdot)
    f = ca.Function("f", [robot.q, robot.z], [C_printed, C_K])
    G = lambda q: num(robot.dynamics.G(q))  # noqa: E731
    worst_term, worst_skew = 0.0, 0.0
    for _ in range(20):
        q, z = random_state(rng, robot)
        Cp, CK = (num(x) for x in f(q, z))
        missing = reduced_coriolis_vector(q, z, G, robot.params) - Cp @ z  # = Q21 Ġ η in the arm rows
        worst_term = max(worst_term, np.abs(missing).max())
        Q_dot = dQ_star_dt(robot, q, z)
        S = Q_dot - 2 * Cp
        worst_skew = max(worst_skew, np.abs(S + S.T).max())
        np.testing.assert_allclose(CK, 0.5 * Q_dot - 0.5 * (Cp + Cp.T), rtol=0, atol=1e-8)
    assert worst_term > 0.1 and worst_skew > 0.1


def test_preliminary_feedback_restores_property_2_for_any_factorisation(robot, rng):
    """With the printed (6) and its C_K, u = −(B*)⁻¹ C_K z + v turns (7) into a model in v whose
    Coriolis matrix C* + C_K satisfies (8); for the package's own model the feedback is u = v."""
    C_printed, qdot = printed_eq6_C_star(robot, "christoffel")
    C_K = mm.correction_C_K(robot.expr.Q_star, C_printed, robot.q, qdot)
    v = ca.SX.sym("v", 5)
    u = mm.preliminary_feedback(robot.expr.B_star, C_K, robot.z, v)
    # residual of (7) with the printed C* under the feedback, minus the corrected model's
    zdot = ca.SX.sym("zdot", 5)
    lhs = ca.mtimes(robot.expr.Q_star, zdot) + ca.mtimes(C_printed, robot.z) + robot.expr.D_star \
        - ca.mtimes(robot.expr.B_star, u)
    rhs = ca.mtimes(robot.expr.Q_star, zdot) + ca.mtimes(C_printed + C_K, robot.z) + robot.expr.D_star \
        - ca.mtimes(robot.expr.B_star, v)
    f = ca.Function("f", [robot.q, robot.z, v, zdot], [lhs - rhs, u - v])
    for _ in range(10):
        q, z = random_state(rng, robot)
        diff, du = (num(x) for x in f(q, z, rng.normal(size=5), rng.normal(size=5)))
        np.testing.assert_allclose(diff, 0, atol=1e-10)
        assert np.abs(du).max() > 1e-3  # the correction is not zero for the printed model
        v0 = rng.normal(size=5)
        np.testing.assert_allclose(num(robot.dynamics.preliminary_feedback(q, z, v0)).ravel(), v0, atol=1e-12)


def test_jacobian_factorisation_same_vector_needs_correction(robot, rng):
    q_s, qd_s = robot.q, robot.expr.qdot
    C_j = mm.coriolis_matrix(robot.expr.M, q_s, qd_s, "jacobian")
    f = ca.Function("f", [q_s, qd_s], [C_j])
    for _ in range(20):
        q, _ = random_state(rng, robot)
        qd = rng.normal(size=8)
        Cj, Cc = num(f(q, qd)), num(robot.dynamics.C(q, qd))
        np.testing.assert_allclose(Cj @ qd, Cc @ qd, atol=1e-12)
        assert np.abs(Cj - Cc).max() > 1e-3
    with pytest.raises(ValueError, match="factorisation"):
        mm.coriolis_matrix(robot.expr.M, q_s, qd_s, "bogus")


def integrate_free_motion(robot, q0, z0, t_grid):
    x = ca.vertcat(robot.q, robot.z)
    qdot, zdot = robot.dynamics.forward(robot.q, robot.z, np.zeros(robot.nz))
    F = ca.integrator("free", "cvodes", {"x": x, "ode": ca.vertcat(qdot, zdot)}, 0.0, t_grid,
                      {"abstol": 1e-12, "reltol": 1e-12})
    return num(F(x0=np.concatenate([q0, z0]))["xf"]).T


def test_free_motion_conserves_energy_and_respects_constraints(robot, rng):
    q0, _ = random_state(rng, robot)
    z0 = np.array([0.4, -0.3, 1.5, 0.2, -2.0])
    t = np.linspace(0, 3, 3001)[1:]
    X = np.vstack([np.concatenate([q0, z0]), integrate_free_motion(robot, q0, z0, t)])
    E = np.array([float(robot.dynamics.energy(xk[:8], xk[8:])) for xk in X])
    assert np.ptp(E) < 1e-8 * abs(E[0]) + 1e-9
    assert np.ptp(X[:, 6]) > 0.05  # gravity moved the prismatic joint: not a trivial motion
    h = t[1] - t[0]
    qdot_fd = (X[2:, :8] - X[:-2, :8]) / (2 * h)
    residual = [num(robot.dynamics.A(qk)) @ v for qk, v in zip(X[1:-1, :8], qdot_fd)]
    assert np.abs(residual).max() < 1e-4  # O(h^2) of the finite difference


def test_holding_torques_keep_robot_at_rest(robot, rng):
    """u = (B*)⁻¹ D* are the statics by hand: the prismatic joint carries (m2 + m3) g, joint 3
    the moment m3 g (l3/2) cos θ3; the wheels and θ1 nothing; and the robot stays at rest."""
    P = robot.params
    for _ in range(20):
        q, _ = random_state(rng, robot)
        u_hold = np.linalg.solve(num(robot.dynamics.B_star(q)), num(robot.dynamics.D_star(q)).ravel())
        statics = [0, 0, 0, (P.m2 + P.m3) * P.g, P.m3 * P.g * P.l3 / 2 * np.cos(q[7])]
        np.testing.assert_allclose(u_hold, statics, atol=1e-12)
        qdot, zdot = robot.dynamics.forward(q, np.zeros(5), u_hold)
        np.testing.assert_allclose(num(zdot), 0, atol=1e-12)
        np.testing.assert_allclose(num(qdot), 0, atol=0)


def test_inverse_dynamics_inverts_forward_dynamics(robot, rng):
    for _ in range(50):
        q, z = random_state(rng, robot)
        u = rng.normal(0, 5, 5)
        _, zdot = robot.dynamics.forward(q, z, u)
        np.testing.assert_allclose(num(robot.dynamics.inverse(q, z, zdot)).ravel(), u, atol=1e-9)


def test_reduced_model_is_projection_of_full_model(robot, rng):
    for _ in range(20):
        q, z = random_state(rng, robot)
        G = num(robot.dynamics.G(q))
        np.testing.assert_allclose(num(robot.dynamics.Q_star(q)), G.T @ num(robot.dynamics.M(q)) @ G,
                                   atol=1e-12)
        np.testing.assert_allclose(num(robot.dynamics.D_star(q)).ravel(),
                                   G.T @ num(robot.dynamics.D(q)).ravel(), atol=1e-12)
        np.testing.assert_allclose(num(robot.dynamics.B_star(q)), G.T @ num(robot.dynamics.B(q)))


def test_reduced_coriolis_is_projection_of_full_model(robot, rng):
    """C* z = G_fᵀ (C(q, G z) G z + M Ġ z), Ġ by finite differences, at random headings too:
    checks that evaluating the reduced model at the invariant coordinates = 0 is exact."""
    for _ in range(20):
        q, z = random_state(rng, robot)
        G = num(robot.dynamics.G(q))
        qdot = G @ z
        h = 1e-6
        G_dot = (num(robot.dynamics.G(q + h * qdot)) - num(robot.dynamics.G(q - h * qdot))) / (2 * h)
        full = G.T @ (num(robot.dynamics.C(q, qdot)) @ qdot + num(robot.dynamics.M(q)) @ G_dot @ z)
        np.testing.assert_allclose(num(robot.dynamics.C_star(q, z)) @ z, full, atol=1e-8)


def test_paper_robot_api_and_overrides():
    robot = mm.paper_robot(a=0.25, l2=0.35)
    assert robot.name == "rtr_unicycle" and robot.nq == 8 and robot.nz == 5
    assert robot.q_names == ("x", "y", "theta", "phi_R", "phi_L", "theta1", "theta2", "theta3")
    assert robot.params.a == 0.25 and robot.params.l2 == 0.35
    ee = ca.Function("ee", [robot.q], [robot.end_effector_local()])
    np.testing.assert_allclose(num(ee([0, 0, 0, 0, 0, 0, 0.1, 0])).ravel(), [0.25 + 0.35 + 0.2, 0, 0.1])
    with pytest.raises(TypeError, match="wheelbase"):
        mm.paper_robot(wheelbase=1.0)


@pytest.mark.parametrize("field", ["l2", "l3", "b", "r", "m_p", "I_p", "m_w", "I_w", "I_wd",
                                   "m1", "I1", "m2", "I2", "m3", "I3"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_non_physical_parameters_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        mm.RobotParameters(**{field: value})


def test_parameters_accept_any_real_number_and_store_floats():
    P = mm.RobotParameters(l2=np.float32(0.25), a=1, m1=np.int64(3))
    assert all(type(v) is float for v in P.as_dict().values())
    assert P.a == 1.0 and P.l2 == pytest.approx(0.25)


def test_parameter_types_and_gravity():
    with pytest.raises(TypeError, match="l2"):
        mm.RobotParameters(l2="0.3")
    with pytest.raises(ValueError, match="g"):
        mm.RobotParameters(g=-9.81)
    assert mm.RobotParameters(g=0.0).g == 0.0


UNICYCLE = dict(b=0.5, r=0.1, m_p=10.0, I_p=1.0, m_w=1.0, I_w=0.01, I_wd=0.005)
RTR = dict(a=0.1, l2=0.3, l3=0.2, m1=1.0, I1=0.1, m2=1.0, I2=0.1, m3=1.0, I3=0.1)


@pytest.mark.parametrize("make, key, size", [
    (lambda v: mm.UnicyclePlatform(**UNICYCLE, effort_limits=v), "UnicyclePlatform.effort_limits", 2),
    (lambda v: mm.UnicyclePlatform(**UNICYCLE, velocity_limits=v), "UnicyclePlatform.velocity_limits", 2),
    (lambda v: mm.CarLikePlatform(effort_limits=v), "CarLikePlatform.effort_limits", 2),
    (lambda v: mm.OmniPlatform(velocity_limits=v), "OmniPlatform.velocity_limits", 3),
    (lambda v: mm.RTRArm(**RTR, effort_limits=v), "RTRArm.effort_limits", 3),
])
def test_limits_are_positive_per_actuator_inf_unlimited_and_refused_by_name(make, key, size):
    kept = make([2.5] + [np.inf] * (size - 1))
    assert getattr(kept, key.split(".")[1]) == (2.5,) + (np.inf,) * (size - 1)
    for bad in ([1.0] * (size + 1), [1.0] * (size - 1) + [0.0], [np.nan] * size, [-1.0] * size, "12"):
        with pytest.raises(ValueError, match=re.escape(key)):
            make(bad)
