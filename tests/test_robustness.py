"""Beyond the paper: parameter mismatch, measurement noise and torque saturation degrade gracefully."""
import numpy as np
import pytest

import mm_casadi as mm


@pytest.fixture(scope="module")
def scenario():
    return mm.paper_scenario(t_final=5.0)


@pytest.fixture(scope="module")
def nominal(scenario):
    return scenario.run(method="rk4")


def scaled_plant(factor, names=("m_p", "I_p", "m_w", "I_w", "I_wd", "m1", "I1", "m2", "I2", "m3", "I3")):
    P = mm.RobotParameters()
    return mm.paper_robot(**{k: getattr(P, k) * factor for k in names})


def deviation(result):
    return np.abs(result.e - result.closed_form(100, 100)).max()


@pytest.mark.slow
@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_inertial_mismatch_gives_bounded_errors(scenario, factor):
    """Measured over 5 s (both factors): e_z(5 s) within 0.44 % of (1 − f) g / K_p; on X, Y,
    x_p, y_p the deviation from the closed form peaks at 3.5e-3 m in the first second and
    settles at 6.2e-4 m (a residual forced by the oscillating y_pd, the same at 10 s)."""
    result = scenario.run(plant=scaled_plant(factor))
    assert result.completed
    # every inertia ×f: the plant gets ż = v/f + (1/f − 1)·g on the prismatic joint, so z_p
    # settles at e = (1 − f)·g/K_p
    assert result.e[-1, 4] == pytest.approx((1 - factor) * 9.81 / 100, rel=0.01)
    off = np.abs(result.e - result.closed_form())[:, :4]
    assert 1e-3 < off.max() < 1e-2
    assert off[result.t >= 4.0].max() < 1.5e-3
    assert np.all(np.isfinite(result.u))


@pytest.mark.slow
def test_wheel_radius_mismatch_is_tolerated(scenario):
    result = scenario.run(plant=mm.paper_robot(r=0.08 * 1.2))
    assert result.completed and 1e-3 < deviation(result) < 1e-2  # measured 3.6e-3 m


@pytest.mark.slow
def test_zero_noise_is_no_noise_and_noise_is_reproducible():
    scenario = mm.paper_scenario(t_final=1.0)
    nominal = scenario.run(method="rk4")
    quiet = scenario.run(method="rk4", noise_std=0.0)
    np.testing.assert_array_equal(quiet.q, nominal.q)
    a = scenario.run(method="rk4", noise_std=1e-3, seed=7)
    b = scenario.run(method="rk4", noise_std=1e-3, seed=7)
    c = scenario.run(method="rk4", noise_std=1e-3, seed=8)
    np.testing.assert_array_equal(a.q, b.q)
    assert np.abs(a.q - c.q).max() > 0
    assert 5e-5 < deviation(a) < 5e-4  # noise shows, the loop stays near the closed form (1.1e-4 in 1 s, 1.6e-4 in 5)
    assert np.abs(a.u - nominal.u).max() > 0.1  # the recorded u is the noisy one applied


@pytest.mark.slow
def test_the_plant_moves_with_its_true_state_not_the_measured_one(scenario):
    """Noise enters the controller only: the recorded states obey the kinematics q̇ = G(q) z
    exactly (trapezoid over each 1 ms step, after the 0.1 s fast transient). Measured
    1.4e-7 with noise σ = 1e-3 (seed 3; 1.5e-7 to 2.2e-7 for seeds 7, 11; 5.1e-8 without noise);
    a plant moved with the measured state misses by 1.0e-4."""
    result = scenario.run(method="rk4", noise_std=1e-3, seed=3)
    G = scenario.robot.dynamics.G
    n = result.t.size
    qdot = np.einsum("nij,nj->ni", np.array(G.map(n)(result.q.T)).reshape(8, n, 5).transpose(1, 0, 2), result.z)
    dt = result.t[1] - result.t[0]
    residual = result.q[1:] - result.q[:-1] - dt / 2 * (qdot[1:] + qdot[:-1])
    assert np.abs(residual[result.t[:-1] >= 0.1]).max() < 5e-7


@pytest.mark.slow
def test_saturation_bounds_the_applied_torque(scenario, nominal):
    limits = np.array([60.0, 60.0, 20.0, 20.0, 3.0])
    result = scenario.run(method="rk4", u_max=limits)
    assert result.completed
    assert np.all(np.abs(result.u) <= limits + 1e-12)
    assert np.abs(nominal.u).max(axis=0)[0] > limits[0]  # it was active
    assert 3e-3 < deviation(result) < 3e-2  # measured 8.8e-3 m, while saturated
    # and it converges back to the unsaturated response (measured 6.0e-5 m apart at 5 s)
    assert np.abs(result.e[-1] - nominal.e[-1]).max() < 2e-4
    loose = scenario.run(method="rk4", u_max=1e6)
    np.testing.assert_allclose(loose.q, nominal.q, rtol=0, atol=1e-14)


@pytest.mark.parametrize("kwargs, name", [
    (dict(noise_std=1e-3, method="cvodes"), "rk4"), (dict(noise_std=-1.0, method="rk4"), "noise_std"),
    (dict(u_max=-5.0), "u_max"), (dict(u_max=[1, 2]), "u_max"), (dict(chunk=0), "chunk"),
])
def test_robustness_options_are_validated(scenario, kwargs, name):
    with pytest.raises(ValueError, match=name):
        scenario.run(**kwargs)
