"""Steerable platforms: the car-like (1, 1) platform, the structure of an output choice, the
dynamic extension (third-order closed form, det Φ_m,ext), start and pre-flight, C parity."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm


def num(x):
    return np.array(x, dtype=float)


@pytest.fixture(scope="module")
def car():
    return mm.CarLikePlatform()


@pytest.fixture(scope="module")
def robot(car):
    P = mm.RobotParameters()
    arm = mm.RTRArm(a=0.3, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)
    return mm.build_model("rtr_car", car, arm, P.g, P)


def random_car_state(rng, robot):
    """Angles on [−π, π], the steering angle within ±1.2 rad (G holds tan β), θ2 within ±0.3 m."""
    q = rng.uniform(-np.pi, np.pi, robot.nq)
    q[3] = rng.uniform(-1.2, 1.2)
    q[robot.n_platform + 1] = rng.uniform(-0.3, 0.3)
    return q, rng.normal(size=robot.nz)


# -- the platform -------------------------------------------------------------------------------

def test_constraints_annihilate_kinematics_and_inputs_by_virtual_work(robot, car, rng):
    for _ in range(50):
        q, _ = random_car_state(rng, robot)
        A, G = num(robot.dynamics.A(q)), num(robot.dynamics.G(q))
        assert A.shape == (6, 11) and G.shape == (11, 5)
        np.testing.assert_allclose(A @ G, 0, atol=1e-14)
        assert np.linalg.matrix_rank(A) == 6 and np.linalg.matrix_rank(G) == 5
        # virtual work: the differential's torque τ does τ (φ̇_RR + φ̇_RL)/2 = τ v / r
        np.testing.assert_allclose(num(robot.dynamics.B_star(q)), np.diag([1 / car.r, 1, 1, 1, 1]),
                                   atol=1e-14)


def test_ackermann_wheels_roll_without_slip_and_parallel_steering_locks(car, rng):
    q_m = ca.SX.sym("q", 8)
    G = ca.Function("G", [q_m], [car.kinematics_matrix(q_m)])
    L, bf = car.L, car.b_f
    for _ in range(30):
        theta, beta = rng.uniform(-np.pi, np.pi), rng.uniform(-1.0, 1.0)
        qdot = num(G(np.r_[0, 0, theta, beta, 0, 0, 0, 0])) @ [1.0, rng.normal()]
        omega = qdot[2]
        np.testing.assert_allclose(omega, np.tan(beta) / L, rtol=1e-13)
        for side, lateral, spin in ((+1, bf, 7), (-1, -bf, 6)):
            # steer angle from the instantaneous centre (0, L / tan β), by hand
            beta_i = np.arctan2(L, L / np.tan(beta) - lateral) if beta > 0 else \
                -np.arctan2(L, -L / np.tan(beta) + lateral)
            p_dot = qdot[:2] + omega * np.array([-np.sin(theta) * L - np.cos(theta) * lateral,
                                                 np.cos(theta) * L - np.sin(theta) * lateral])
            heading = np.array([np.cos(theta + beta_i), np.sin(theta + beta_i)])
            lateral_dir = np.array([-heading[1], heading[0]])
            assert abs(p_dot @ lateral_dir) < 1e-13              # no lateral slip
            np.testing.assert_allclose(p_dot @ heading, car.r_f * qdot[spin], rtol=1e-12)  # rolls
    # both front wheels at the same angle β: with the rear axle, rank 3 on (ẋ, ẏ, θ̇) — locked
    theta, beta = 0.3, 0.4
    rows = [[-np.sin(theta), np.cos(theta), 0]]
    for lateral in (bf, -bf):
        rows.append([-np.sin(theta + beta), np.cos(theta + beta),
                     L * np.cos(beta) + lateral * np.sin(beta)])
    assert np.linalg.matrix_rank(np.array(rows), tol=1e-9) == 3


def test_platform_kinetic_energy_equals_hand_derivation(car, rng):
    q_m, qd_m = ca.SX.sym("q", 8), ca.SX.sym("qd", 8)
    T = ca.Function("T", [q_m, qd_m], [mm.kinetic_energy(car.bodies(q_m), q_m, qd_m)])
    L, bf = car.L, car.b_f
    for _ in range(30):
        q = rng.uniform(-np.pi, np.pi, 8)
        q[3] = rng.uniform(-1.2, 1.2)
        qd = rng.normal(size=8)  # any velocity, not only admissible ones
        x, y, th, beta = q[:4]
        dx, dy, dth, dbeta, dRR, dRL, dFR, dFL = qd
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])

        def point_speed2(p):  # |v_O + θ̇ ẑ × R p|²
            v = np.array([dx, dy]) + dth * R @ np.array([-p[1], p[0]])
            return v @ v
        E = 0.5 * car.m_c * point_speed2((car.d_c, 0)) + 0.5 * car.I_c * dth**2
        for lateral, spin in ((-car.b, dRR), (car.b, dRL)):
            E += 0.5 * car.m_w * point_speed2((0, lateral)) + 0.5 * car.I_w * spin**2 + 0.5 * car.I_wd * dth**2
        t_ = np.tan(beta)
        for s, spin in ((-1, dFR), (+1, dFL)):
            # Ackermann: tan β_i = L t / (L − s b_f t), so dβ_i/dβ = L² / (((L − s b_f t)² + L² t²) cos² β)
            dbeta_i = L**2 / (((L - s * bf * t_) ** 2 + L**2 * t_**2) * np.cos(beta) ** 2) * dbeta
            E += 0.5 * (car.m_f + car.m_k) * point_speed2((L, s * bf))
            E += 0.5 * (car.I_fd + car.I_k) * (dth + dbeta_i) ** 2 + 0.5 * car.I_f * spin**2
        np.testing.assert_allclose(float(T(q, qd)), E, rtol=1e-12)


def test_property_1_and_reduced_model_at_random_headings(robot, rng):
    for _ in range(50):
        q, _ = random_car_state(rng, robot)
        Q = num(robot.dynamics.Q_star(q))
        np.testing.assert_allclose(Q, Q.T, atol=1e-13)
        assert np.linalg.eigvalsh(Q).min() > 1e-4
        G = num(robot.dynamics.G(q))  # the full model at the random heading and wheel angles
        np.testing.assert_allclose(Q, G.T @ num(robot.dynamics.M(q)) @ G, atol=1e-12)


def test_free_motion_conserves_energy_under_gravity(robot, rng):
    q0, _ = random_car_state(rng, robot)
    q0[3] = 0.2
    z0 = np.array([0.5, 0.3, 1.0, 0.2, -1.5])
    x = ca.vertcat(robot.q, robot.z)
    qdot, zdot = robot.dynamics.forward(robot.q, robot.z, np.zeros(robot.nz))
    t = np.linspace(0, 3, 301)[1:]
    F = ca.integrator("free", "cvodes", {"x": x, "ode": ca.vertcat(qdot, zdot)}, 0.0, t,
                      {"abstol": 1e-12, "reltol": 1e-12})
    X = np.vstack([np.r_[q0, z0], num(F(x0=np.r_[q0, z0])["xf"]).T])
    E = np.array([float(robot.dynamics.energy(xk[:11], xk[11:])) for xk in X])
    assert np.ptp(E) < 1e-8 * abs(E[0]) + 1e-9
    assert np.ptp(X[:, 9]) > 0.05 and np.ptp(X[:, 3]) > 0.05  # gravity and the free steering moved
    assert np.abs(X[:, 3]).max() < 1.5


def test_holding_torques_are_the_statics_by_hand(robot, rng):
    P = robot.params
    for _ in range(20):
        q, _ = random_car_state(rng, robot)
        u_hold = np.linalg.solve(num(robot.dynamics.B_star(q)), num(robot.dynamics.D_star(q)).ravel())
        statics = [0, 0, 0, (P.m2 + P.m3) * P.g, P.m3 * P.g * P.l3 / 2 * np.cos(q[10])]
        np.testing.assert_allclose(u_hold, statics, atol=1e-12)
        qdot, zdot = robot.dynamics.forward(q, np.zeros(5), u_hold)
        np.testing.assert_allclose(num(zdot), 0, atol=1e-12)


def test_car_like_parameters_are_validated():
    assert mm.CarLikePlatform(**mm.CarLikePlatform.default_parameters()).L == 0.5
    with pytest.raises(ValueError, match="L"):
        mm.CarLikePlatform(L=0.0)
    with pytest.raises(ValueError, match="m_k"):
        mm.CarLikePlatform(m_k=float("nan"))
    with pytest.raises(ValueError, match="beta_max"):
        mm.CarLikePlatform(beta_max=1.5)   # the inner wheel would pass 90°: tan 1.5 > L / b_f


# -- structure of an output choice ---------------------------------------------------------------

def test_decouplability_finds_the_late_steering_input(robot):
    d = mm.decouplability(mm.mazur_outputs(robot))
    never = None
    # by hand: X, Y see the drive and the arm through Φ (order 2), β only through θ̇ = v tan β / L
    # differentiated once more (order 3); θ2 moves z_p only; y2 = y2(q_r) sees no platform input
    expected = ((2, 3, 2, never, 2), (2, 3, 2, never, 2), (never, never, 2, never, 2),
                (never, never, 2, never, 2), (never, never, never, 2, 2))
    assert d.orders == expected
    assert d.relative_degrees == (2, 2, 2, 2, 2) and (d.rank, d.size) == (4, 5)
    assert d.unseen == ("dbeta_dot",) and not d.decouplable
    report = d.report()
    assert "dbeta_dot reaches X, Y first at order 3" in report and "rank 4 of 5" in report
    assert "tau_steer" in report and "no static decoupling" in report


def test_decouplability_of_the_papers_robot():
    d = mm.decouplability(mm.mazur_outputs(mm.paper_robot()))
    assert d.decouplable and d.rank == 5 and d.unseen == ()
    assert all(r == 2 for r in d.relative_degrees)
    assert "static input-output decoupling exists" in str(d)


@pytest.mark.xfail(not hasattr(mm.OutputMap, "structure"), strict=False,
                   reason="OutputMap.structure and the static controller's StructurallySingularError "
                          "come with the general outputs (issue 9), not yet on main")
def test_static_controller_refuses_the_car_naming_the_steering_input(robot):
    with pytest.raises(mm.StructurallySingularError) as info:
        mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    named = str(info.value) + " ".join(info.value.unseen)
    assert "dbeta" in named or "tau_steer" in named
    assert (info.value.rank, info.value.size) == (4, 5)
