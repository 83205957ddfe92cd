"""A law with a state of its own in C: the extended law of the car-like example through the
generated C API (control_state), compile_controller and cc.simulate (RK4, DOP853, sampled)."""
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.scenario_file.files import load_scenario

REPO = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow  # one compile of the car-like extended law (~30-60 s)


@pytest.fixture(scope="module")
def car():
    return load_scenario(REPO / "examples" / "car_like.toml").scenario


@pytest.fixture(scope="module")
def compiled(car, build_dir):
    return mm.compile_controller(car.controller, car.trajectory, build_dir=build_dir)


def test_the_c_law_with_a_state_equals_python(car, compiled, rng):
    law = car.controller
    assert compiled.n_state == law.n_state == 4 and compiled.terms == ("yd", "yd_dot", "yd_ddot", "yd_dddot")
    assert compiled.parameters.gains == ("K0", "K1", "K2") and "control" not in compiled.library.functions
    with pytest.raises(mm.LibraryError, match="control_state"):
        compiled.library.functions["law_batch"]
    reference = law.reference(car.trajectory)
    checked = 0
    for _ in range(300):
        q = car.q0 + rng.normal(scale=0.3, size=car.robot.nq)
        z, xi = car.z0 + rng.normal(scale=0.3, size=car.robot.nz), rng.normal(size=law.n_state)
        terms = [np.asarray(a).ravel() for a in reference(rng.uniform(0, 10))]
        try:
            want = law.torque(q, z, xi, *terms)
        except mm.SingularConfigurationError:
            with pytest.raises(mm.SingularConfigurationError):
                compiled.torque(q, z, xi, *terms)
            continue
        got = compiled.torque(q, z, xi, *terms)
        for a, b in zip(got, want):
            assert np.abs(a - b).max() <= 1e-10 * max(np.abs(b).max(), 1.0)
        checked += 1
    assert checked >= 100
    with pytest.raises(ValueError, match="4 trajectory terms"):
        compiled.torque(car.q0, car.z0, np.zeros(4), *terms[:3])


def test_the_compiled_closed_loops_equal_python(car, compiled):
    law, T = car.controller, 1.5
    python = mm.simulate(car.robot, law, car.trajectory, T, car.q0, car.z0, method="rk4", dt=1e-3)
    c = compiled.simulate(car.q0, car.z0, t_final=T, dt=1e-3)
    assert c.completed and c.method == "compiled_rk4" and c.q.shape == python.q.shape
    for key in ("q", "z", "controller_state", "u", "e", "det_Phi_m", "det_Phi_r"):
        a, b = getattr(c, key), getattr(python, key)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(b).max(), 1.0), key
    # the extended law's det Φ_m,ext = v x_p / (L cos² β) by hand (x_p: the third output), not the static Φ's
    L = car.robot.platform.L
    by_hand = c.z[:, 0] * c.y[:, 2] / (L * np.cos(c.q[:, 3]) ** 2)
    np.testing.assert_allclose(np.abs(c.det_Phi_m), np.abs(by_hand), rtol=1e-9)
    # DOP853: the third-order closed form of the errors (independent of either integrator)
    d = compiled.simulate(car.q0, car.z0, t_final=T, dt=1e-2, method="dop853", rtol=1e-11, atol=1e-11)
    assert d.completed and np.abs(d.e - law.closed_form(d, car.trajectory)).max() < 1e-8
    assert np.abs(d.q[-1] - python.q[-1]).max() < 1e-8  # RK4 at 1 ms is within 1e-9 of the exact flow here
    # sampled, one period of delay: the law's state steps once per period, as in Python
    kw = dict(method="rk4", dt=1e-3, control_period=5e-3, delay=1)
    ps = mm.simulate(car.robot, law, car.trajectory, T, car.q0, car.z0, **kw)
    cs = compiled.simulate(car.q0, car.z0, t_final=T, dt=1e-3, control_period=5e-3, delay=1)
    assert cs.method == "compiled_sampled_rk4"
    for key in ("q", "z", "controller_state", "u"):
        a, b = getattr(cs, key), getattr(ps, key)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(b).max(), 1.0), key
    start = compiled.simulate(car.q0, car.z0, t_final=0.2, state0=np.full(4, 0.1))
    np.testing.assert_array_equal(start.controller_state[0], np.full(4, 0.1))


def test_the_engine_runs_a_law_with_a_state_through_the_compiled_backend(car):
    law = car.controller
    run = mm.simulate(car.robot, law, car.trajectory, 0.5, car.q0, car.z0, method="dop853", dt=1e-2, rtol=1e-10,
                      atol=1e-10, state0=np.full(4, 0.01))
    assert run.method == "compiled_dop853" and run.completed
    np.testing.assert_array_equal(run.controller_state[0], np.full(4, 0.01))
    assert np.abs(run.e - law.closed_form(run, car.trajectory)).max() < 1e-8  # measured 7e-12
