"""Sampled-data control: rates against the continuous closed form, delay, predictor, stability limits."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import sampled


@pytest.fixture(scope="module")
def scenario():
    return mm.paper_scenario(t_final=2.0)


def deviation(result):
    return np.abs(result.e - result.closed_form(100, 100)).max()


@pytest.fixture(scope="module")
def runs(scenario):
    """Deviation from the continuous closed form over 2 s, by (period, delay, predictor)."""
    cases = [(1e-4, 0, None), (1e-3, 0, None), (1e-3, 1, None), (1e-4, 0, "mid"), (1e-3, 0, "mid")]
    out = {}
    for period, delay, predictor in cases:
        result = scenario.run(method="rk4", dt=1e-3, control_period=period, delay=delay, predictor=predictor)
        assert result.completed and result.method == "sampled_rk4"
        out[period, delay, predictor] = deviation(result)
    return out


@pytest.mark.slow
def test_zero_order_hold_converges_at_first_order(runs, scenario):
    ratio = runs[1e-3, 0, None] / runs[1e-4, 0, None]
    assert 9.5 < ratio < 10.5  # measured 10.0
    continuous = deviation(scenario.run(method="rk4", dt=1e-3))
    assert continuous < 1e-3 * runs[1e-4, 0, None]  # the hold, not the integrator, makes the deviation


@pytest.mark.slow
def test_one_sample_of_delay_triples_the_deviation(runs):
    assert 2.8 < runs[1e-3, 1, None] / runs[1e-3, 0, None] < 3.2  # measured 3.0


@pytest.mark.slow
def test_a_mid_interval_predictor_recovers_at_short_periods(runs):
    assert runs[1e-4, 0, None] / runs[1e-4, 0, "mid"] > 50   # measured 100
    assert runs[1e-3, 0, None] / runs[1e-3, 0, "mid"] > 8    # measured 10


@pytest.mark.slow
def test_the_input_is_held_over_each_period(scenario):
    result = scenario.run(method="rk4", dt=1e-3, control_period=5e-3)
    U = result.u[:-1].reshape(-1, 5, 5)  # 400 periods of 5 output samples
    assert np.all(U == U[:, :1, :]) and np.all(np.abs(np.diff(U[:, 0, :], axis=0)).max(axis=1) > 0)
    k = 37  # the held input is the law at the sample, with y_d there
    np.testing.assert_allclose(U[k, 0], scenario.controller.torque(result.q[5 * k], result.z[5 * k],
                                                                    *scenario.trajectory(result.t[5 * k])), rtol=1e-12)


@pytest.mark.slow
def test_cvodes_between_samples_agrees_with_rk4_substeps(scenario):
    rk4 = scenario.run(method="rk4", dt=1e-3, control_period=5e-3)
    cvodes = scenario.run(method="cvodes", dt=1e-3, control_period=5e-3)
    assert cvodes.method == "sampled_cvodes"
    np.testing.assert_allclose(cvodes.q, rk4.q, rtol=0, atol=1e-8)  # measured 5.6e-10


@pytest.mark.slow
def test_the_plant_follows_the_true_state_under_noise(scenario):
    """Noise enters only the controller's measurement: the recorded states obey q̇ = G(q) z."""
    noisy = scenario.run(method="rk4", dt=1e-3, control_period=1e-3, noise_std=1e-3, seed=3)
    again = scenario.run(method="rk4", dt=1e-3, control_period=1e-3, noise_std=1e-3, seed=3)
    np.testing.assert_array_equal(noisy.q, again.q)
    G = scenario.robot.dynamics.G
    mid = 0.5 * (noisy.q[1:] + noisy.q[:-1])
    rates = np.array([np.array(G(q)) @ z for q, z in zip(mid, 0.5 * (noisy.z[1:] + noisy.z[:-1]))])
    residual = np.abs(np.diff(noisy.q, axis=0) / 1e-3 - rates).max()
    assert residual < 1e-4  # measured O(dt²) ~ 1e-6; the noise (1e-3) would show as > 1e-1
    clean = scenario.run(method="rk4", dt=1e-3, control_period=1e-3)
    assert np.abs(noisy.u - clean.u).max() > 1  # the controller did see the noise


def test_error_transition_by_hand():
    """Without delay or predictor, one period of ë = a with a = −K_p e − K_d ė held is
    [[1 − K_p T²/2, T − K_d T²/2], [−K_p T, 1 − K_d T]]; its stability limit T < 2/K_d
    (Jury: 1 + trace + det = 4 − 2 K_d T > 0) when 2/K_d < 2 K_d/K_p."""
    for Kp, Kd, T in ((100.0, 100.0, 0.01), (25.0, 10.0, 0.07), (4.0, 6.0, 0.3)):
        A = sampled.error_transition(Kp, Kd, T)
        np.testing.assert_allclose(A[:2, :2], [[1 - Kp * T ** 2 / 2, T - Kd * T ** 2 / 2], [-Kp * T, 1 - Kd * T]],
                                   rtol=1e-14, atol=1e-15)
        assert sampled.largest_stable_period(Kp, Kd) == pytest.approx(min(2 / Kd, 2 * Kd / Kp), rel=1e-9)
    assert sampled.largest_stable_period(100, 100, delay=1) < sampled.largest_stable_period(100, 100) / 2


@pytest.mark.slow
def test_the_largest_stable_period_bounds_the_nonlinear_loop():
    """One sample of delay with K_p = K_d = 100: 9.95 ms by the linear analysis; the robot's
    loop converges at 8 ms and diverges (an event, not an exception) at 12 ms."""
    limit = sampled.largest_stable_period(100, 100, delay=1)
    assert 9.9e-3 < limit < 1e-2
    s = mm.paper_scenario(t_final=3.0)
    stable = s.run(method="rk4", dt=1e-3, control_period=8e-3, delay=1)
    assert stable.completed and np.abs(stable.e[-1]).max() < 0.05
    unstable = s.run(method="rk4", dt=1e-3, control_period=1.2e-2, delay=1)
    # (the preset's torque limits stop the divergence first: |tau_R| = 378 N m > 300 N m at 0.036 s)
    assert not unstable.completed and unstable.event.condition in ("platform", "arm", "integrator_failure", "torque_limit")
    assert np.all(np.isfinite(unstable.q)) and unstable.t[-1] < 3.0


def test_bad_sampling_arguments(scenario):
    for kwargs, name in ((dict(control_period=3e-4), "multiples"), (dict(control_period=-1e-3), "control_period"),
                         (dict(control_period=1e-3, delay=-1), "delay"), (dict(control_period=1e-3, delay=0.5), "delay"),
                         (dict(control_period=1e-3, predictor="middle"), "predictor"),
                         (dict(control_period=3e-3), "t_final"), (dict(delay=1), "control_period")):
        with pytest.raises(ValueError, match=name):
            mm.paper_scenario(t_final=1.0).run(**({"method": "rk4", "dt": 1e-3} | kwargs))
    for kwargs, name in ((dict(Kp=-1.0), "Kp"), (dict(Kd=np.nan), "Kd"), (dict(control_period=0.0), "control_period"),
                         (dict(delay=-2), "delay"), (dict(predictor="x"), "predictor")):
        with pytest.raises(ValueError, match=name):
            sampled.spectral_radius(**(dict(Kp=100.0, Kd=100.0, control_period=1e-3) | kwargs))


def test_a_singular_start_is_refused(scenario):
    q = scenario.q0.copy()
    q[7] = 0.0
    with pytest.raises(mm.SingularConfigurationError, match="arm"):
        mm.simulate(scenario.robot, scenario.controller, scenario.trajectory, 1.0, q, scenario.z0,
                    method="rk4", control_period=1e-3)


def test_sampling_grid():
    assert sampled.sampling_grid(5.0, 1e-3, 1e-4) == (50000, 1, 1e-4, 10)   # outputs every 10th step
    assert sampled.sampling_grid(5.0, 1e-3, 5e-3) == (1000, 5, 1e-3, 1)     # 5 RK4 steps per period
    assert sampled.sampling_grid(0.02, 2e-3, 2e-3) == (10, 1, 2e-3, 1)
    with pytest.raises(ValueError, match="t_final"):
        sampled.sampling_grid(0.0105, 1e-3, 1e-3)


@pytest.mark.slow
def test_a_controller_with_its_own_state_updates_it_once_per_period():
    """The car-like platform's extended controller (integrators ξ): sampled, its errors leave the
    third-order closed form at first order in the period, and ξ is held between samples."""
    import casadi as ca

    robot = mm.build_model("rtr_car", mm.CarLikePlatform(),
                           mm.RTRArm(a=0.3, l2=0.3, l3=0.2, m1=2.0, I1=0.0025, m2=1.0, I2=0.0075, m3=0.5,
                                     I3=0.0017), 9.81)
    ext = mm.ExtendedController(robot, mm.mazur_outputs(robot), K0=24, K1=26, K2=9)
    t = ca.SX.sym("t")
    circle = mm.DesiredTrajectory(t, ca.vertcat(0.55 + 2 * ca.sin(0.3 * t), 2 * (1 - ca.cos(0.3 * t)), 0.55,
                                                -0.1 * ca.cos(t), 0.05 * ca.sin(t)))
    check = mm.steerable_preflight(ext, circle, 4.0)
    q0 = np.r_[0.02, -0.03, 0, check.beta[0], 0, 0, 0, 0, robot.arm.inverse_kinematics([0.55, -0.1, 0.0])[0]]
    z0 = [check.v[0], 0, 0, 0, 0]
    runs = {T: mm.simulate(robot, ext, circle, 4.0, q0, z0, method="rk4", control_period=T) for T in (1e-3, 1e-2)}
    deviations = {T: np.abs(r.e - ext.closed_form(r, circle)).max() for T, r in runs.items()}
    assert all(r.completed for r in runs.values())
    assert 8 < deviations[1e-2] / deviations[1e-3] < 12  # measured 9.3 over 10 s
    xi = runs[1e-2].controller_state
    assert xi.shape == (4001, ext.n_state) and np.all(xi[1:10] == xi[0]) and np.any(xi[10] != xi[0])
