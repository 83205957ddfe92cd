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
    outputs = mm.mazur_outputs(mm.paper_robot())
    d = mm.decouplability(outputs)
    assert d.decouplable and d.rank == 5 and d.unseen == ()
    assert all(r == 2 for r in d.relative_degrees)
    assert "static input-output decoupling exists" in str(d)
    for bad in ({"samples": 0}, {"max_order": 1.5}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            mm.decouplability(outputs, **bad)


def test_static_controller_refuses_the_car_naming_the_steering_input(robot):
    with pytest.raises(mm.StructurallySingularError) as info:
        mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    named = str(info.value) + " ".join(info.value.unseen)
    assert "dbeta" in named or "tau_steer" in named
    assert (info.value.rank, info.value.size) == (4, 5)


# -- the dynamic extension -----------------------------------------------------------------------

GAIN_SETS = [(24.0, 26.0, 9.0),   # poles −2, −3, −4
             (15.0, 11.0, 5.0)]   # poles −3, −1 ± 2i


@pytest.fixture(scope="module")
def circle():
    """The end-effector on a circle of radius 2 m at 0.6 m/s, the arm target moving in the frame."""
    t = ca.SX.sym("t")
    return mm.DesiredTrajectory(t, ca.vertcat(0.55 + 2 * ca.sin(0.3 * t), 2 * (1 - ca.cos(0.3 * t)), 0.55,
                                              -0.1 * ca.cos(t), 0.05 * ca.sin(t)), "circle")


@pytest.fixture(scope="module")
def extended(robot):
    return mm.ExtendedController(robot, mm.mazur_outputs(robot), *GAIN_SETS[0])


def moving_start(robot, v0=0.6, beta0=0.2):
    """Off the reference by a few cm, already moving at v0 (the extended law is singular at rest)."""
    q0 = np.zeros(robot.nq)
    q0[:4] = [0.02, -0.03, 0.0, beta0]
    q0[robot.n_platform:] = robot.arm.inverse_kinematics([0.55, -0.1, 0.0])[0]
    return q0, np.r_[v0, np.zeros(robot.nz - 1)]


@pytest.mark.parametrize("poles", [[-2, -3, -4], [-3, -3, -3], [-1, -1, -5], [-3, -1 + 2j, -1 - 2j]])
def test_third_order_closed_form_equals_numerical_solution(poles):
    c = np.real(np.poly(poles))  # s³ + K2 s² + K1 s + K0
    x = ca.SX.sym("x", 3)
    t = np.linspace(0, 10, 501)
    ode = ca.vertcat(x[1], x[2], -c[1] * x[2] - c[2] * x[1] - c[3] * x[0])
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ode}, 0, t[1:], {"abstol": 1e-13, "reltol": 1e-13})
    x0 = np.array([0.3, -1.0, 2.0])
    reference = np.r_[x0[0], num(F(x0=x0)["xf"])[0]]
    got = mm.third_order_error(*x0, c[3], c[2], c[1], t)[:, 0]
    np.testing.assert_allclose(got, reference, atol=1e-10)


def test_gains_must_be_hurwitz(robot):
    out = mm.mazur_outputs(robot)
    with pytest.raises(ValueError, match="K2·K1 > K0"):
        mm.ExtendedController(robot, out, [24, 24, 24, 24, 60], 26, 2)   # 2·26 = 52 < 60 on output 4
    with pytest.raises(ValueError, match="K1"):
        mm.ExtendedController(robot, out, 24, -1, 9)


def test_extension_integrates_the_early_inputs_and_phi_ext_is_block_triangular(robot, extended, rng):
    assert extended.integrated == (0, 2, 3, 4)  # drive and arm: order 2; the steering, order 3, not
    assert extended.state_names == ("v_dot", "dtheta1_dot", "dtheta2_dot", "dtheta3_dot")
    for _ in range(50):
        q, z = random_car_state(rng, robot)
        Phi = num(extended.decoupling_matrix(q, z))
        det_m, det_r = (float(v) for v in extended.dets(q, z))
        np.testing.assert_allclose(Phi[2:, :2], 0, atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(Phi), det_m * det_r, rtol=1e-9, atol=1e-12)


def test_det_phi_m_ext_equals_its_closed_form_at_random_states(robot, car, extended, rng):
    P = robot.params
    for _ in range(250):
        q, z = random_car_state(rng, robot)
        z[0] = rng.choice([-1, 1]) * rng.uniform(0.1, 2.0)  # |v| >= 0.1 m/s
        theta1, theta3 = q[8], q[10]
        x_p = 0.3 + (P.l2 + P.l3 * np.cos(theta3)) * np.cos(theta1)  # RTR base at a = 0.3 m
        expected = z[0] * x_p / (car.L * np.cos(q[3]) ** 2)
        det_m, det_r = (float(v) for v in extended.dets(q, z))
        assert abs(det_m - expected) <= 1e-12 * max(1.0, abs(expected))
        np.testing.assert_allclose(det_r, -P.l3 * np.sin(theta3) * (P.l2 + P.l3 * np.cos(theta3)), atol=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("gains", GAIN_SETS)
def test_extended_closed_loop_errors_equal_the_third_order_closed_form(robot, circle, gains):
    controller = mm.ExtendedController(robot, mm.mazur_outputs(robot), *gains)
    q0, z0 = moving_start(robot)
    result = mm.simulate(robot, controller, circle, 10.0, q0, z0, state0=[0.1, 0.0, 0.0, -0.2])
    assert result.completed and result.controller_state.shape == (10001, 4)
    assert result.z[:, 0].min() > 0.3 and np.ptp(result.q[:, 2]) > 2.0  # moving, and curved
    e_ddot0 = controller.error_accelerations(result, circle)[0]
    assert np.abs(result.e[0]).max() > 0.02 and np.abs(e_ddot0).max() > 0.05  # a real transient
    assert np.abs(result.e - controller.closed_form(result, circle)).max() < 1e-8
    # the integrators are the accelerations: ξ = (v̇, q̈_r) of the simulated motion
    h = result.t[1] - result.t[0]
    accel = (result.z[2:, [0, 2, 3, 4]] - result.z[:-2, [0, 2, 3, 4]]) / (2 * h)
    np.testing.assert_allclose(result.controller_state[1:-1], accel, atol=1e-4)


def test_extended_law_refuses_a_start_from_rest(robot, extended, circle):
    q0, _ = moving_start(robot)
    with pytest.raises(mm.SingularConfigurationError) as info:
        mm.simulate(robot, extended, circle, 1.0, q0, np.zeros(robot.nz))
    assert info.value.condition == "speed" and info.value.time == 0.0 and info.value.unit == "m/s"
    with pytest.raises(mm.SingularConfigurationError, match="speed"):
        extended.torque(q0, np.zeros(robot.nz), np.zeros(4), *mm.desired_derivatives(circle)(0.0))


def test_extension_is_refused_where_the_static_law_works():
    robot = mm.paper_robot()
    with pytest.raises(ValueError, match="static law"):
        mm.ExtendedController(robot, mm.mazur_outputs(robot), *GAIN_SETS[0])


# -- pre-flight along a reference ----------------------------------------------------------------

def rear_axle_reference(path_x, path_y, d=0.6):
    """Outputs for a rear-axle path p(t): heading θ = atan2(ẏ, ẋ), end-effector d ahead on the axis."""
    t = ca.SX.sym("t")
    px, py = path_x(t), path_y(t)
    theta = ca.atan2(ca.jacobian(py, t), ca.jacobian(px, t))
    return mm.DesiredTrajectory(t, ca.vertcat(px + d * ca.cos(theta), py + d * ca.sin(theta), d, 0, 0), "path")


def test_preflight_flags_a_stop_with_its_time(extended):
    # straight line, decelerating: v(t) = 1 − 0.2 t by hand, |v| < 0.05 m/s from t = 4.75 s on
    reference = rear_axle_reference(lambda t: t - 0.1 * t**2, lambda t: 0 * t)
    report = mm.steerable_preflight(extended, reference, 10.0, theta0=0.0)  # speed threshold 0.05 m/s
    early = report.t < 4.5
    np.testing.assert_allclose(report.v[early], 1 - 0.2 * report.t[early], atol=1e-12)
    v = report.violation
    assert v.condition == "speed" and 4.75 <= v.time <= 4.76 + 1e-9 and abs(v.value) < 0.05
    with pytest.raises(mm.SingularConfigurationError) as info:
        report.raise_if_singular()
    assert info.value.condition == "speed" and info.value.time == pytest.approx(v.time)
    assert "at rest" in str(info.value)


def test_preflight_flags_the_steering_limit_with_its_time(extended, car):
    # rear axle on y = A sin ωt at unit forward speed along x: curvature κ(t) by hand, β = atan(L κ)
    A, w = 0.5, 1.8
    reference = rear_axle_reference(lambda t: t, lambda t: A * ca.sin(w * t))
    report = mm.steerable_preflight(extended, reference, 3.0, theta0=np.arctan(A * w), dt=1e-3)
    t = report.t
    slope = A * w * np.cos(w * t)
    kappa = -A * w**2 * np.sin(w * t) / (1 + slope**2) ** 1.5
    np.testing.assert_allclose(report.theta, np.arctan(slope), atol=1e-8)
    np.testing.assert_allclose(report.v, np.sqrt(1 + slope**2), atol=1e-8)
    np.testing.assert_allclose(report.beta, np.arctan(car.L * kappa), atol=1e-8)
    fine = np.linspace(0, 3, 3_000_001)
    kappa_fine = A * w**2 * np.abs(np.sin(w * fine)) / (1 + (A * w * np.cos(w * fine)) ** 2) ** 1.5
    t_limit = fine[np.argmax(np.arctan(car.L * kappa_fine) > car.beta_max)]
    v = report.violation
    assert v.condition == "beta_max" and abs(v.time - t_limit) < 1e-5 and abs(v.value) > car.beta_max
    with pytest.raises(mm.SteeringLimitError) as info:
        report.raise_if_singular()
    assert info.value.time == pytest.approx(v.time) and "beta_max" in str(info.value)
    # a gentler path is regular all along
    gentle = mm.steerable_preflight(extended, rear_axle_reference(lambda t: t, lambda t: 0.2 * ca.sin(t)),
                                    3.0, theta0=np.arctan(0.2))
    assert gentle.regular and np.abs(gentle.margins.det_Phi_m).min() > 0.5
    # det Φ_m,ext along the reference is v x_p / (L cos² β) with x_p = 0.6 m
    np.testing.assert_allclose(gentle.margins.det_Phi_m, gentle.v * 0.6 / (car.L * np.cos(gentle.beta) ** 2),
                               rtol=1e-12)


# -- the extended law in C -----------------------------------------------------------------------

@pytest.mark.slow
def test_compiled_extended_law_equals_python(robot, extended, tmp_path, rng):
    """The extended law through CasADi's code generator, built with the package's flags and
    called through ctypes, against the same Function evaluated by CasADi (1000 states)."""
    import ctypes
    import subprocess

    from mm_casadi.codegen import STRICT_FLAGS

    f = extended.law_with_gains
    name = f"{robot.name}_ext_law"
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i).shape[0]) for i in range(f.n_in())]
    dense = ca.Function(name, args, [ca.densify(o) for o in f.call(args)], f.name_in(), f.name_out())
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double",
                                        "casadi_int": "long long int"})
    cg.add(dense)
    cg.generate(str(tmp_path) + "/")
    library = tmp_path / f"lib{name}.so"
    subprocess.run(["cc", *STRICT_FLAGS, "-o", str(library), str(tmp_path / f"{name}.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    sizes = [ctypes.c_longlong() for _ in range(4)]
    assert getattr(lib, f"{name}_work")(*(ctypes.byref(s) for s in sizes)) == 0
    n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
    P = ctypes.POINTER(ctypes.c_double)
    w, iw = (ctypes.c_double * max(n_w, 1))(), (ctypes.c_longlong * max(n_iw, 1))()
    outs = [np.zeros(dense.sparsity_out(i).numel()) for i in range(dense.n_out())]
    res = (P * n_res)(*[o.ctypes.data_as(P) for o in outs])
    worst = 0.0
    for _ in range(1000):
        q, z = random_car_state(rng, robot)
        z[0] = rng.choice([-1, 1]) * rng.uniform(0.1, 2.0)
        q[8], q[10] = rng.uniform(-1.2, 1.2), rng.uniform(-2.8, -0.3)  # x_p > 0.1 m, sin θ3 ≠ 0
        values = [q, z, rng.normal(size=4), *rng.normal(size=(4, 5)), *(np.asarray(g) for g in
                                                                          (extended.K0, extended.K1, extended.K2))]
        values = [np.ascontiguousarray(v, dtype=float) for v in values]
        arg = (P * n_arg)(*[v.ctypes.data_as(P) for v in values])
        assert getattr(lib, name)(arg, res, iw, w, 0) == 0
        for got, want in zip(outs, f(*values)):
            want = num(want).ravel()
            worst = max(worst, np.abs(got - want).max() / max(1.0, np.abs(want).max()))
    assert worst <= 1e-10


@pytest.mark.parametrize("K0, K1, K2", [(6.0, 2.0, 3.0), (52.0, 26.0, 2.0), (1.0, 1.0, 1.0)])
def test_marginally_stable_gains_with_K2_K1_equal_to_K0_are_refused(robot, K0, K1, K2):
    """``K2·K1 = K0`` puts two roots of ``s³ + K2 s² + K1 s + K0`` on the imaginary axis
    (``(s + K2)(s² + K1)``): not Hurwitz, the error oscillates for ever."""
    assert np.roots([1.0, K2, K1, K0]).real.max() > -1e-7
    with pytest.raises(ValueError, match="not Hurwitz"):
        mm.ExtendedController(robot, mm.mazur_outputs(robot), K0, K1, K2)
