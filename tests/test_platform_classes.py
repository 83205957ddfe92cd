"""The three-input steerable classes (1, 2) and (2, 1): wheel geometry, reduced model, structure of
the natural outputs, the extended determinant in closed form, closed-form tracking, the castor's
condition; and ``platform_of_class`` for every class the package has."""
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.scenario_file import load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
P = mm.RobotParameters()
XY_HEADING = mm.OutputSpec("xy_heading", (mm.WorldPoint("tool", axes="XY"), mm.Heading()), (mm.PlatformPoint("tool"),))
XY_YAW = mm.OutputSpec("xy_yaw", (mm.WorldPoint("tool", axes="XY"), mm.ToolAngle("yaw", relative_to="world")),
                       (mm.PlatformPoint("tool"),))
GAIN_SETS = [(24.0, 26.0, 9.0),   # poles −2, −3, −4
             (15.0, 11.0, 5.0)]   # poles −3, −1 ± 2i


def num(x):
    return np.array(x, dtype=float)


def rtr(a):
    return mm.RTRArm(a=a, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)


@pytest.fixture(scope="module")
def dual():
    return mm.build_model("rtr_dual", mm.DualSteerPlatform(), rtr(0.3), P.g, P)


@pytest.fixture(scope="module")
def steered():
    return mm.build_model("rtr_steered", mm.SteeredWheelPlatform(), rtr(-0.2), P.g, P)


@pytest.fixture(scope="module", params=["dual", "steered"])
def robot(request):
    return request.getfixturevalue(request.param)


def random_state(rng, robot):
    """Angles on [−π, π], steering angles within ±1.2 rad (G holds tan β), θ2 within ±0.3 m."""
    q = rng.uniform(-np.pi, np.pi, robot.nq)
    q[list(robot.platform.steering_indices)] = rng.uniform(-1.2, 1.2, len(robot.platform.steering_indices))
    q[robot.n_platform + 1] = rng.uniform(-0.3, 0.3)
    return q, rng.normal(size=robot.nz)


# -- wheel geometry, written here from the drawings (not from the package's A) ------------------

def wheels_by_hand(platform, q_m):
    """``[(centre 2-vector SX, heading angle SX, spin coordinate, radius)]`` of every wheel."""
    x, y, th = q_m[0], q_m[1], q_m[2]

    def at(px, py):
        return ca.vertcat(x + ca.cos(th) * px - ca.sin(th) * py, y + ca.sin(th) * px + ca.cos(th) * py)
    if isinstance(platform, mm.DualSteerPlatform):
        L = platform.L
        return [(at(L / 2, 0), th + q_m[3], q_m[5], platform.r), (at(-L / 2, 0), th + q_m[4], q_m[6], platform.r)]
    p, g = platform, q_m[4]
    castor = at(p.c_x - p.d * ca.cos(g), p.c_y - p.d * ca.sin(g))  # trails its swivel axis by d
    return [(at(0, 0), th + q_m[3], q_m[5], p.r), (castor, th + g, q_m[6], p.r_c)]


def test_every_wheel_rolls_without_slipping(robot, rng):
    """Contact point velocity = centre velocity + spin × (contact − centre) = ṗ − r φ̇ h = 0 for
    every admissible motion q̇ = G η: the centre moves at r φ̇ along the wheel plane, not across."""
    platform = robot.platform
    q_m, qd_m = ca.SX.sym("q", robot.n_platform), ca.SX.sym("qd", robot.n_platform)
    checks = []
    for centre, psi, spin, radius in wheels_by_hand(platform, q_m):
        v = ca.jtimes(centre, q_m, qd_m)
        h = ca.vertcat(ca.cos(psi), ca.sin(psi))
        spin_rate = ca.jtimes(spin, q_m, qd_m)
        checks.append(ca.vertcat(v - radius * spin_rate * h, ca.dot(v, ca.vertcat(-h[1], h[0]))))
    f = ca.Function("contact", [q_m, qd_m], [ca.vertcat(*checks)])
    G = ca.Function("G", [q_m], [platform.kinematics_matrix(q_m)])
    for _ in range(100):
        q = random_state(rng, robot)[0][:robot.n_platform]
        qd = num(G(q)) @ rng.normal(size=3)
        assert np.abs(qd).max() > 0.1
        np.testing.assert_allclose(num(f(q, qd)).ravel(), 0, atol=1e-12)


def test_constraints_kinematics_and_virtual_work_of_the_inputs(robot, rng):
    platform = robot.platform
    for _ in range(50):
        q, _ = random_state(rng, robot)
        A, G = num(robot.dynamics.A(q)), num(robot.dynamics.G(q))
        assert A.shape == (4, robot.nq) and np.linalg.matrix_rank(A) == 4 and np.linalg.matrix_rank(G) == 6
        np.testing.assert_allclose(A @ G, 0, atol=1e-14)
        B_star = num(robot.dynamics.B_star(q))
        expected = np.eye(6)
        if isinstance(platform, mm.DualSteerPlatform):
            # centre differential: τ/2 on each spin, φ̇_i = v/(r cos β_i) -> power τ v (sec β_f + sec β_r)/(2r)
            expected[0, 0] = (1 / np.cos(q[3]) + 1 / np.cos(q[4])) / (2 * platform.r)
        else:
            beta, gamma = q[3], q[4]
            lever = platform.c_x * np.sin(gamma) - platform.c_y * np.cos(gamma)
            expected[:3, :3] = [[1 / platform.r, 0, np.cos(beta - gamma) / platform.r_c],
                                [0, 0, lever / platform.r_c], [0, 1, 0]]
            np.testing.assert_allclose(np.linalg.det(B_star[:3, :3]), -lever / (platform.r * platform.r_c),
                                       rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(B_star, expected, atol=1e-13)


def test_drive_and_steering_alone_leave_the_class_2_1_without_yaw_authority(steered, rng):
    """Without the driven castor ``B*`` has rank 2: nothing gives a yaw moment about W."""
    for _ in range(10):
        q, _ = random_state(rng, steered)
        assert np.linalg.matrix_rank(num(steered.dynamics.B_star(q))[:3, :2]) == 2
        assert np.allclose(num(steered.dynamics.B_star(q))[1, :2], 0)


def test_platform_kinetic_energy_equals_hand_derivation(robot, rng):
    """T of the platform's bodies at any velocity (admissible or not), summed by hand: each body's
    mass at its centre's speed, its yaw inertia at the yaw rate it turns with, wheels' spin."""
    platform, n = robot.platform, robot.n_platform
    q_m, qd_m = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    T = ca.Function("T", [q_m, qd_m], [mm.kinetic_energy(platform.bodies(q_m), q_m, qd_m)])
    for _ in range(30):
        q, qd = random_state(rng, robot)[0][:n], rng.normal(size=n)
        th, dth = q[2], qd[2]
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])

        def speed2(p, p_dot=(0.0, 0.0)):  # |v_O + θ̇ ẑ × R p + R ṗ|² of a point p(t) in the platform frame
            v = qd[:2] + dth * R @ np.array([-p[1], p[0]]) + R @ np.asarray(p_dot)
            return v @ v
        p = platform
        E = 0.5 * p.m_c * speed2((p.d_c, 0)) + 0.5 * p.I_c * dth**2
        if isinstance(p, mm.DualSteerPlatform):
            for x_i, steer, spin in ((p.L / 2, 3, 5), (-p.L / 2, 4, 6)):
                E += 0.5 * (p.m_w + p.m_k) * speed2((x_i, 0)) + 0.5 * (p.I_wd + p.I_k) * (dth + qd[steer]) ** 2
                E += 0.5 * p.I_w * qd[spin] ** 2
        else:
            g, dg = q[4], qd[4]
            E += 0.5 * (p.m_w + p.m_k) * speed2((0, 0)) + 0.5 * (p.I_wd + p.I_k) * (dth + qd[3]) ** 2
            E += 0.5 * p.I_w * qd[5] ** 2
            E += 0.5 * p.m_s * speed2((p.c_x, p.c_y)) + 0.5 * p.I_s * (dth + dg) ** 2
            wheel = (p.c_x - p.d * np.cos(g), p.c_y - p.d * np.sin(g))
            E += 0.5 * p.m_cw * speed2(wheel, (p.d * np.sin(g) * dg, -p.d * np.cos(g) * dg))
            E += 0.5 * p.I_cwd * (dth + dg) ** 2 + 0.5 * p.I_cw * qd[6] ** 2
        np.testing.assert_allclose(float(T(q, qd)), E, rtol=1e-12)


def test_property_1_and_the_reduced_model(robot, rng):
    for _ in range(30):
        q, _ = random_state(rng, robot)
        Q = num(robot.dynamics.Q_star(q))
        np.testing.assert_allclose(Q, Q.T, atol=1e-13)
        assert np.linalg.eigvalsh(Q).min() > 1e-4
        G = num(robot.dynamics.G(q))
        np.testing.assert_allclose(Q, G.T @ num(robot.dynamics.M(q)) @ G, atol=1e-12)


def test_free_motion_conserves_energy_under_gravity(robot, rng):
    q0, _ = random_state(rng, robot)
    q0[list(robot.platform.steering_indices)] = 0.2
    z0 = np.array([0.5, 0.3, -0.2, 1.0, 0.2, -1.5])
    x = ca.vertcat(robot.q, robot.z)
    qdot, zdot = robot.dynamics.forward(robot.q, robot.z, np.zeros(robot.nz))
    t = np.linspace(0, 2, 201)[1:]
    F = ca.integrator("free", "cvodes", {"x": x, "ode": ca.vertcat(qdot, zdot)}, 0.0, t,
                      {"abstol": 1e-12, "reltol": 1e-12})
    X = np.vstack([np.r_[q0, z0], num(F(x0=np.r_[q0, z0])["xf"]).T])
    E = np.array([float(robot.dynamics.energy(xk[:robot.nq], xk[robot.nq:])) for xk in X])
    assert np.ptp(E) < 1e-8 * abs(E[0]) + 1e-9
    assert np.ptp(X[:, robot.n_platform + 1]) > 0.05 and np.ptp(X[:, 3]) > 0.02  # gravity, free steering


def test_holding_torques_are_the_statics_by_hand(robot, rng):
    for _ in range(20):
        q, _ = random_state(rng, robot)
        u_hold = np.linalg.solve(num(robot.dynamics.B_star(q)), num(robot.dynamics.D_star(q)).ravel())
        statics = [0, 0, 0, 0, (P.m2 + P.m3) * P.g, P.m3 * P.g * P.l3 / 2 * np.cos(q[robot.n_platform + 2])]
        np.testing.assert_allclose(u_hold, statics, atol=1e-11)


@pytest.mark.parametrize("cls, index", [(mm.DualSteerPlatform, 3), (mm.SteeredWheelPlatform, 4)])
def test_build_model_verifies_invariant_coordinates(cls, index):
    """A steering (or swivel) angle declared invariant is refused: the reduced model depends on it."""
    wrong = type("Wrong", (cls,), {"invariant_coordinates": tuple(sorted((*cls.invariant_coordinates, index)))})
    with pytest.raises(ValueError, match=cls.coordinate_names[index]):
        mm.build_model("wrong", wrong(), rtr(0.3), P.g, P)


def test_defaults_build_with_no_arguments_and_bad_parameters_are_named():
    for cls in (mm.DualSteerPlatform, mm.SteeredWheelPlatform):
        assert cls() is not None and cls(**cls.default_parameters()).beta_max == cls().beta_max
        assert cls().footprint().shape[1] == 2
    with pytest.raises(ValueError, match="L"):
        mm.DualSteerPlatform(L=0.0)
    with pytest.raises(ValueError, match="beta_max"):
        mm.DualSteerPlatform(beta_max=1.6)
    with pytest.raises(ValueError, match="m_k"):
        mm.DualSteerPlatform(m_k=float("nan"))
    with pytest.raises(ValueError, match="swivel"):
        mm.SteeredWheelPlatform(c_x=0.0, c_y=0.0)
    with pytest.raises(ValueError, match="d must be > 0"):
        mm.SteeredWheelPlatform(d=-0.01)


def test_platform_of_class_covers_every_class():
    expected = {(3, 0): mm.OmniPlatform, (2, 0): mm.UnicyclePlatform, (2, 1): mm.SteeredWheelPlatform,
                (1, 1): mm.CarLikePlatform, (1, 2): mm.DualSteerPlatform}
    for key, cls in expected.items():
        assert mm.platform_of_class(key) is cls and mm.platform_of_class(list(key)) is cls
        platform = cls(**cls.default_parameters())
        assert len(platform.auxiliary_names) == key[0] + key[1]  # m + s inputs
    with pytest.raises(ValueError, match=r"no platform of class \(3, 1\)"):
        mm.platform_of_class((3, 1))
    with pytest.raises(ValueError, match="pair of integers"):
        mm.platform_of_class("12")


# -- structure of the natural output choices ----------------------------------------------------

NEVER = None
# by hand, inputs w = (v̇, β̈_f, β̈_r, θ̈1, θ̈2, θ̈3) for (1, 2): X, Y and θ see v through G (order 2),
# the steering only through tan β in G, differentiated once more (order 3); the tool's world yaw is
# θ + θ1; (x_p, y_p, z_p) = the RTR's; for (2, 1) w = (v̇, ω̇, β̈, θ̈): θ sees ω only, X, Y see v, ω at 2
ORDERS = {
    ("dual", "xy_heading"): ((2, 3, 3, 2, NEVER, 2), (2, 3, 3, 2, NEVER, 2), (2, 3, 3, NEVER, NEVER, NEVER)),
    ("dual", "xy_yaw"): ((2, 3, 3, 2, NEVER, 2), (2, 3, 3, 2, NEVER, 2), (2, 3, 3, 2, NEVER, NEVER)),
    ("steered", "xy_heading"): ((2, 2, 3, 2, NEVER, 2), (2, 2, 3, 2, NEVER, 2), (NEVER, 2, NEVER, NEVER, NEVER, NEVER)),
    ("steered", "xy_yaw"): ((2, 2, 3, 2, NEVER, 2), (2, 2, 3, 2, NEVER, 2), (NEVER, 2, NEVER, 2, NEVER, NEVER)),
}
ARM_ORDERS = ((NEVER,) * 3 + (2, NEVER, 2), (NEVER,) * 3 + (2, NEVER, 2), (NEVER,) * 4 + (2, 2))


@pytest.mark.parametrize("name, spec", [("dual", XY_HEADING), ("dual", XY_YAW), ("steered", XY_HEADING),
                                        ("steered", XY_YAW)])
def test_decouplability_equals_the_hand_derivation_and_the_static_law_refuses(request, name, spec):
    robot = request.getfixturevalue(name)
    outputs = mm.output_map(robot, spec)
    d = mm.decouplability(outputs)
    assert d.orders == ORDERS[name, spec.name] + ARM_ORDERS
    steering = ("dbeta_f_dot", "dbeta_r_dot") if name == "dual" else ("dbeta_dot",)
    assert d.relative_degrees == (2,) * 6 and (d.rank, d.size) == (6 - len(steering), 6)
    assert d.unseen == steering and not d.decouplable
    assert "no static decoupling" in d.report()
    with pytest.raises(mm.StructurallySingularError) as info:
        mm.DecouplingController(robot, outputs, 100, 100)
    assert all(s[:-4] in str(info.value) for s in steering)  # the steering rates, named
    assert (info.value.rank, info.value.size) == (6 - len(steering), 6)


# -- the dynamic extension -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def extended(robot):
    return mm.ExtendedController(robot, mm.output_map(robot, XY_HEADING), *GAIN_SETS[0])


def test_extension_integrates_drive_yaw_and_arm_and_names_its_conditions(robot, extended):
    if isinstance(robot.platform, mm.DualSteerPlatform):
        assert extended.integrated == (0, 3, 4, 5)
        assert extended.outputs.condition_names == ("speed", "steering", "arm")
    else:
        assert extended.integrated == (0, 1, 3, 4, 5)
        assert extended.outputs.condition_names == ("speed", "arm", "castor")
        assert extended.outputs.conditions[2].unit == "m"


@pytest.mark.parametrize("spec", [XY_HEADING, pytest.param(XY_YAW, marks=pytest.mark.slow)])
def test_extended_determinant_equals_its_closed_form_at_random_states(robot, spec, rng):
    """det Φ_m,ext = −v² sec² β_f sec² β_r / L on (1, 2) and −v on (2, 1) (derivation in the
    platforms' docstrings), wherever the tool is and for either world-fixed third output."""
    ext = mm.ExtendedController(robot, mm.output_map(robot, spec), *GAIN_SETS[0])
    platform = robot.platform
    for _ in range(200):
        q, z = random_state(rng, robot)
        q[robot.n_platform + 2] = rng.uniform(-1.2, 1.2)  # cos θ3 > 0: the tool's yaw is defined
        if isinstance(platform, mm.DualSteerPlatform):
            expected = -z[0] ** 2 / (platform.L * np.cos(q[3]) ** 2 * np.cos(q[4]) ** 2)
        else:
            expected = -z[0]
        det_m, det_r = (float(v) for v in ext.dets(q, z))
        assert abs(det_m - expected) <= 1e-12 * max(1.0, abs(expected))
        theta3 = q[robot.n_platform + 2]
        np.testing.assert_allclose(det_r, -P.l3 * np.sin(theta3) * (P.l2 + P.l3 * np.cos(theta3)), atol=1e-14)
        Phi = num(ext.decoupling_matrix(q, z))
        np.testing.assert_allclose(Phi[3:, :3], 0, atol=1e-14)


def example(robot):
    return "class_1_2" if isinstance(robot.platform, mm.DualSteerPlatform) else "class_2_1"


@pytest.mark.slow
@pytest.mark.parametrize("gains", GAIN_SETS)
def test_scenario_files_track_with_the_third_order_closed_form_for_10_s(robot, gains):
    keys = ("controller.K0", "controller.K1", "controller.K2")
    run = load_scenario(EXAMPLES / f"{example(robot)}.toml", dict(zip(keys, gains)))
    result = run.simulate()
    controller = run.scenario.controller
    assert result.completed and result.t[-1] == pytest.approx(10.0)
    assert type(run.scenario.robot.platform) is type(robot.platform)
    assert np.ptp(result.q[:, 2]) > 2.5 and result.z[:, 0].min() > 0.4  # curved, and moving
    e_ddot0 = controller.error_accelerations(result, run.scenario.trajectory)[0]
    assert np.abs(result.e[0]).max() > 0.02 and np.abs(e_ddot0).max() > 0.05  # a real transient
    assert np.abs(result.e - run.closed_form(result)).max() < 1e-8
    if isinstance(robot.platform, mm.SteeredWheelPlatform):  # the castor stayed regular
        lever = robot.platform.c_x * np.sin(result.q[:, 4]) - robot.platform.c_y * np.cos(result.q[:, 4])
        assert lever.min() > 0.1


# -- pre-flight and the castor's condition -------------------------------------------------------

@pytest.mark.slow
def test_preflight_follows_the_platform_that_the_outputs_fix(robot, extended):
    """On a circle the steering and the castor settle: the pre-flight's β (and γ) against the
    steady state by hand (tool 0.45 or 0.1 m ahead on the axis, heading along the path)."""
    run = load_scenario(EXAMPLES / f"{example(robot)}.toml")
    q0 = run.scenario.q0
    report = mm.steerable_preflight(extended, run.scenario.trajectory, 4.0, q_r0=q0[robot.n_platform:],
                                    gamma0=q0[4])
    assert report.regular
    t, platform = report.t, robot.platform
    x_p, y_p, y_p_dot = num(run.scenario.trajectory(t)[0][:, 3]), -0.1 * np.cos(t), 0.1 * np.sin(t)
    u = 0.6 + 0.3 * y_p  # the reference point's velocity in the platform frame: tool's minus ω J p − ṗ
    w = -0.3 * x_p - y_p_dot
    if isinstance(platform, mm.DualSteerPlatform):
        np.testing.assert_allclose(report.steering[:, 0], np.arctan((w + 0.3 * platform.L / 2) / u), atol=1e-12)
        np.testing.assert_allclose(report.steering[:, 1], np.arctan((w - 0.3 * platform.L / 2) / u), atol=1e-12)
        np.testing.assert_allclose(report.v, u, atol=1e-12)
        np.testing.assert_allclose(report.margins.det_Phi_m, -u**2 / (platform.L * np.cos(report.steering[:, 0])**2
                                                                       * np.cos(report.steering[:, 1])**2), rtol=1e-10)
    else:
        np.testing.assert_allclose(report.beta, np.arctan(w / u), atol=1e-12)
        np.testing.assert_allclose(report.v, np.hypot(u, w), atol=1e-12)
        assert report.margins.margins["castor"].min() > 0.2
        # the castor trails its swivel point C: heading along ṗ_C by hand, lagging by about
        # ω d / |ṗ_C| ≈ 0.025 rad (the chassis turns under it at ω = 0.3 rad/s)
        c_dot = (u - 0.3 * platform.c_y, w + 0.3 * platform.c_x)
        settled = t > 1
        lag = report.swivel[settled] - np.arctan2(c_dot[1], c_dot[0])[settled]
        assert np.abs(lag).max() < 0.04 and abs(np.mean(lag) + 0.3 * platform.d / 0.6) < 0.01
        assert np.ptp(report.swivel) > 0.1  # it moves with the arm's wave


@pytest.fixture(scope="module")
def right_turn():
    """W on a clockwise circle of radius R = 1.45 m, heading along it: the castor settles at
    atan2(0.5, R − 0.2) = atan(0.4), exactly along the line from its swivel to W (B* singular)."""
    R, w0, t = 1.45, 0.4, ca.SX.sym("t")
    th = -w0 * t
    Wx, Wy = R * ca.sin(w0 * t), -R + R * ca.cos(w0 * t)
    x_p = 0.1
    return mm.DesiredTrajectory(t, ca.vertcat(Wx + ca.cos(th) * x_p, Wy + ca.sin(th) * x_p, th, x_p, 0, 0.05),
                                "right_turn"), R * w0, w0


@pytest.mark.slow
def test_castor_condition_stops_a_run_before_B_star_becomes_singular(steered, right_turn):
    trajectory, v0, w0 = right_turn
    platform = steered.platform
    assert platform.singular_swivel == pytest.approx(np.arctan(0.4))
    ext = mm.ExtendedController(steered, mm.output_map(steered, XY_HEADING), *GAIN_SETS[0])
    q0 = np.zeros(steered.nq)
    q0[steered.n_platform:] = steered.arm.inverse_kinematics([0.1, 0.0, 0.05])[0]
    z0 = np.r_[v0, -w0, np.zeros(4)]  # on the reference, moving
    report = mm.steerable_preflight(ext, trajectory, 1.5, q_r0=q0[steered.n_platform:], gamma0=0.0, dt=1e-3)
    v = report.violation
    assert v.condition == "castor" and 0.05 < v.time < 1.0 and abs(v.value) < 0.02
    # it settles where γ̇ = 0 by hand: |ṗ_C| sin(atan(0.4) − γ) = ω d, past the singular angle
    speed_C = w0 * np.hypot(0.5, 1.25)
    assert abs(report.swivel[-1] - (np.arctan(0.4) + np.arcsin(w0 * platform.d / speed_C))) < 1e-6
    assert report.margins.margins["castor"][-1] < 0 < report.margins.margins["castor"][0]
    with pytest.raises(mm.SingularConfigurationError) as info:
        mm.simulate(steered, ext, trajectory, 1.0, q0, z0)  # its pre-flight samples every 10 ms
    assert info.value.condition == "castor" and info.value.unit == "m"
    assert info.value.time == pytest.approx(v.time, abs=1e-2)
    result = mm.simulate(steered, ext, trajectory, 1.0, q0, z0, preflight=False)
    assert not result.completed and result.event.condition == "castor"
    assert result.event.time == pytest.approx(v.time, abs=2e-3)
    lever = platform.c_x * np.sin(result.q[-1, 4]) - platform.c_y * np.cos(result.q[-1, 4])
    assert abs(result.event.margin) < 0.02 and 0.015 < abs(lever) < 0.025  # stopped at the threshold
    # (the last sample kept is the last regular one), with B* still invertible:
    B = num(steered.dynamics.B_star(result.q[-1]))
    assert abs(np.linalg.det(B[:3, :3])) > 0.015 / (platform.r * platform.r_c) * 0.99
