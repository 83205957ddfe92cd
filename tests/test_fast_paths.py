"""The fast compiled paths: the exported right-hand side, the adaptive DOP853 closed loop in C, the CPython extension."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.simulate import closed_loop
from conftest import random_state


@pytest.fixture(scope="module")
def scenario():
    return mm.paper_scenario()


@pytest.fixture(scope="module")
def compiled(scenario, build_dir):
    return mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=build_dir)


@pytest.fixture(scope="module")
def reference(scenario):
    """CVODES at rtol = atol = 1e-13 on a 10 ms grid, and the scale of every state along it."""
    run = scenario.run(method="cvodes", dt=1e-2, rtol=1e-13, atol=1e-13)
    X = np.c_[run.q, run.z]
    return X, np.maximum(1.0, np.abs(X).max(axis=0))


def scaled_error(X, reference):
    """max over samples and states of |x − x_ref| / max(1, max_t |x_ref|): the wheel angles reach
    ~250 rad, the arm's coordinates ~1."""
    X_ref, scale = reference
    return float((np.abs(X - X_ref[:len(X)]) / scale).max())


def test_the_exported_rhs_is_the_closed_loop(compiled, scenario, rng):
    loop = closed_loop(scenario.robot, scenario.controller, scenario.trajectory).expand()
    rhs, nx = compiled.library.functions["rhs"], compiled.nq + compiled.nz
    q, z = random_state(rng, scenario.robot, 200)
    worst = 0.0
    for k in range(200):
        x, t = np.r_[q[k], z[k]], rng.uniform(0, 10)
        want = np.asarray(loop(t, x, np.zeros(nx))[0]).ravel()
        got = np.empty(nx)
        assert rhs(t, x.ctypes.data, compiled.p.ctypes.data, got.ctypes.data) == 0
        worst = max(worst, np.abs(got - want).max() / max(1.0, np.abs(want).max()))
    assert worst < 1e-10  # measured ~1e-14 (relative to the largest rate)


def test_dop853_in_c_meets_its_tolerance_against_the_1e13_reference(compiled, scenario, reference):
    # the reference itself: CVODES at 1e-12 and DOP853 at 1e-12 (another method) agree with it far
    # below the tolerances tested here (measured 1.7e-10 and 2.3e-11 over the whole run)
    looser = scenario.run(method="cvodes", dt=1e-2, rtol=1e-12, atol=1e-12)
    assert scaled_error(np.c_[looser.q, looser.z], reference) < 1e-9
    other = compiled.simulate(scenario.q0, scenario.z0, dt=1e-2, method="dop853", rtol=1e-12, atol=1e-12)
    assert scaled_error(np.c_[other.q, other.z], reference) < 1e-10
    # measured: final state 9.6e-8 and 9.2e-11, whole run 1.3e-5 and 1.2e-8 (the start's transient)
    for tol, final, whole in ((1e-6, 4e-7, 5e-5), (1e-8, 4e-10, 5e-8)):
        stats = {}
        run = compiled.simulate(scenario.q0, scenario.z0, dt=1e-2, method="dop853", rtol=tol, atol=tol,
                                stats=stats)
        assert run.completed and run.method == "compiled_dop853" and run.t.size == 1001
        np.testing.assert_array_equal(run.t, 1e-2 * np.arange(1001))
        X = np.c_[run.q, run.z]
        assert scaled_error(X[-1:], (reference[0][-1:], reference[1])) < final
        assert scaled_error(X, reference) < whole  # every row of the dense output
        dense = stats["rhs_evaluations"] - 2 - 12 * (stats["steps"] + stats["rejected_steps"])
        assert dense % 3 == 0 and 0.9 * stats["steps"] <= dense // 3 <= stats["steps"]  # 3 per step with a row
    # the closed-form error dynamics of the exact model, along the whole run
    assert np.abs(run.e - run.closed_form(100, 100)).max() < 1e-9  # measured 1.8e-10


def test_dop853_in_c_takes_scipys_steps(compiled, scenario):
    from scipy.integrate import solve_ivp
    rhs, nx = compiled.library.functions["rhs"], compiled.nq + compiled.nz

    def f(t, x):
        x, out = np.ascontiguousarray(x), np.empty(nx)
        rhs(t, x.ctypes.data, compiled.p.ctypes.data, out.ctypes.data)
        return out
    stats = {}
    run = compiled.simulate(scenario.q0, scenario.z0, t_final=3.0, dt=0.5, method="dop853", rtol=1e-7, atol=1e-9,
                            stats=stats)
    sol = solve_ivp(f, (0.0, 3.0), np.r_[scenario.q0, scenario.z0], method="DOP853", rtol=1e-7, atol=1e-9,
                    dense_output=True)
    assert stats["steps"] == sol.t.size - 1
    np.testing.assert_allclose(np.c_[run.q, run.z], sol.sol(run.t).T, rtol=0, atol=1e-11)  # measured 3e-13


def test_simulate_offers_the_compiled_dop853(scenario, compiled):
    run = mm.simulate(scenario.robot, scenario.controller, scenario.trajectory, 2.0, scenario.q0, scenario.z0,
                      method="dop853", dt=0.01, rtol=1e-9, atol=1e-9)
    direct = compiled.simulate(scenario.q0, scenario.z0, t_final=2.0, dt=0.01, method="dop853", rtol=1e-9, atol=1e-9)
    assert run.method == "compiled_dop853"
    np.testing.assert_allclose(run.q, direct.q, rtol=0, atol=1e-14)
    for bad in ({"noise_std": 1e-3}, {"u_max": 50.0}):
        with pytest.raises(ValueError, match="dop853"):
            mm.simulate(scenario.robot, scenario.controller, scenario.trajectory, 1.0, scenario.q0, scenario.z0,
                        method="dop853", **bad)
    with pytest.raises(ValueError, match="plant"):
        mm.simulate(mm.paper_robot(), scenario.controller, scenario.trajectory, 1.0, scenario.q0, scenario.z0,
                    method="dop853")


def test_dop853_refuses_bad_options_and_stops_at_a_singularity(compiled, scenario, build_dir):
    for bad in ({"rtol": 0.0}, {"atol": -1.0}, {"max_steps": 0}, {"control_period": 1e-3}, {"method": "euler"}):
        with pytest.raises(ValueError):
            compiled.simulate(scenario.q0, scenario.z0, **{"method": "dop853", **bad})
    few = compiled.simulate(scenario.q0, scenario.z0, method="dop853", max_steps=10)
    assert few.event.condition == "integrator_failure" and "max_steps" in few.event.message
    assert 0 < few.t[-1] < 10 and np.all(np.isfinite(few.q))
    t = ca.SX.sym("t")
    towards_axle = mm.DesiredTrajectory(t, ca.vertcat(0.2 - 0.1 * t, 0.3, 0.2 - 0.1 * t, 0.3, 0.0))
    cc = mm.compile_controller(scenario.controller, towards_axle, build_dir=build_dir)
    rk4 = cc.simulate(scenario.q0, scenario.z0, t_final=3.0)
    adaptive = cc.simulate(scenario.q0, scenario.z0, t_final=3.0, method="dop853", rtol=1e-9, atol=1e-9)
    assert adaptive.event.condition == rk4.event.condition == "platform"
    assert abs(adaptive.event.time - rk4.event.time) < 0.05
    assert np.all(np.abs(adaptive.det_Phi_m) * scenario.robot.params.b / 2 >= 0.02)
