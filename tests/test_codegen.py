"""Generated C: parity with the CasADi Functions, runtime parameters, the self-describing build, plain C and C++."""
import ctypes
import json
import os
import shutil
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import codegen
from conftest import needs_pinned_casadi, random_state

REPO = Path(__file__).resolve().parent.parent
SRC = REPO / "codegen"


@pytest.fixture(scope="module")
def scenario(paper):
    return paper


@pytest.fixture(scope="module")
def parametric(scenario, build_dir):
    return mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=build_dir, parametric=True)


def regular_batch(rng, controller, n):
    Q, Z = random_state(rng, controller.robot, n)
    margins = controller.outputs.margins(Q)
    keep = np.all([np.abs(margins[c]) > 2 * t for c, t in zip(controller.outputs.condition_names,
                                                           controller.thresholds)], axis=0)
    Q, Z = Q[keep], Z[keep]
    D = rng.normal(size=(3, Q.shape[0], 5))
    return Q, Z, D[0], D[1], D[2]


def relative_difference(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def python_law(controller, Q, Z, YD, YD_DOT, YD_DDOT):
    return np.asarray(controller.law.map(Q.shape[0])(Q.T, Z.T, YD.T, YD_DOT.T, YD_DDOT.T)).T


# ------------------------------------------------------------------ parity of the law and margins

@pytest.mark.slow
def test_law_parity_on_random_states(compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 1600)
    assert Q.shape[0] >= 1000
    want = python_law(scenario.controller, Q, Z, YD, YD_DOT, YD_DDOT)
    got = compiled.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    rel = np.abs(got - want).max(axis=1) / np.abs(want).max(axis=1)
    assert rel.max() <= 1e-10
    for k in range(0, Q.shape[0], 97):
        one = compiled.torque(Q[k], Z[k], YD[k], YD_DOT[k], YD_DDOT[k])
        assert relative_difference(one, want[k]) <= 1e-10
        np.testing.assert_array_equal(one, got[k])


def test_a_torque_does_not_change_after_the_next_call(compiled, scenario):
    yd = scenario.trajectory(0.2)
    first = compiled.torque(scenario.q0, scenario.z0, *yd)
    kept = first.copy()
    compiled.torque(scenario.q0 + 0.1, scenario.z0 + 1.0, *yd)
    np.testing.assert_array_equal(first, kept)


def test_margins_parity_on_random_states(compiled, scenario, rng):
    Q, _ = random_state(rng, scenario.robot, 1200)
    want = scenario.controller.outputs.margins(Q)
    got = compiled.margins_batch(Q, with_Phi=True)
    for key in ("det_Phi_m", "det_Phi_r", "sigma_min", "platform", "arm"):
        assert relative_difference(got[key], want[key]) <= 1e-10
    Phi = np.array(scenario.controller.outputs.functions["Phi"](Q[7]))
    np.testing.assert_allclose(got["Phi"][7], Phi, rtol=1e-12, atol=1e-15)
    dets = compiled.margins_batch(Q, sigma_min=False)
    assert set(dets) == {"det_Phi_m", "det_Phi_r", "platform", "arm"}
    for key in dets:
        assert relative_difference(dets[key], want[key]) <= 1e-10


def test_compiled_sigma_min_is_accurate_near_singularities(compiled, scenario):
    """At θ3 → 0 the Jacobi SVD keeps relative accuracy on tiny σ_min, where ΦᵀΦ would not."""
    for theta3 in (1e-3, 1e-6, 1e-9):
        q = scenario.q0.copy()
        q[7] = theta3
        Phi = np.array(scenario.controller.outputs.functions["Phi"](q))
        want = np.linalg.svd(Phi, compute_uv=False)[-1]
        got = compiled.margins_batch(q[None, :])["sigma_min"][0]
        assert got == pytest.approx(want, rel=1e-9)


def test_threads_give_sequential_results(compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 400)
    sequential = [compiled.torque(*row) for row in zip(Q, Z, YD, YD_DOT, YD_DDOT)]
    batch = compiled.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    barrier = threading.Barrier(8)

    def work(offset):
        barrier.wait()
        rows = [(k + offset) % Q.shape[0] for k in range(Q.shape[0])]
        out = {k: compiled.torque(Q[k], Z[k], YD[k], YD_DOT[k], YD_DDOT[k]) for k in rows}
        return out, compiled.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)

    with ThreadPoolExecutor(8) as pool:
        for singles, batched in pool.map(work, range(0, 400, 50)):
            for k, u in singles.items():
                np.testing.assert_array_equal(u, sequential[k])
            np.testing.assert_array_equal(batched, batch)


# ------------------------------------------------------------------ runtime parameters

def test_gains_at_run_time_equal_a_controller_built_with_them(compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 200)
    other = mm.DecouplingController(scenario.robot, scenario.controller.outputs, [4, 9, 16, 25, 36],
                                    [4, 6, 8, 10, 12])
    changed = compiled.with_parameters(Kp=other.Kp, Kd=other.Kd)
    assert changed.library is compiled.library and changed.controller is None
    want = python_law(other, Q, Z, YD, YD_DOT, YD_DDOT)
    assert relative_difference(changed.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), want) <= 1e-10
    # a controller with other gains shares the library and uses its own gains everywhere
    assert relative_difference(mm.CompiledController(other, scenario.trajectory, compiled.library)
                               .torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), want) <= 1e-10


@pytest.mark.slow
def test_parametric_default_reproduces_the_fixed_build(parametric, compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 400)
    fixed = compiled.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    assert relative_difference(parametric.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), fixed) <= 1e-12
    names = parametric.parameters.names
    assert names[:7] == ("payload_mass", "payload_x", "payload_y", "payload_z", "m1", "m2", "m3")
    run = parametric.simulate(scenario.q0, scenario.z0, t_final=2.0)
    np.testing.assert_allclose(run.q, compiled.simulate(scenario.q0, scenario.z0, t_final=2.0).q, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_a_payload_at_run_time_equals_regenerating_with_it(parametric, scenario, build_dir, rng):
    mass, position = 0.7, (0.05, -0.02, 0.03)
    robot = mm.with_payload(scenario.robot, mass, position)
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    regenerated = mm.compile_controller(controller, scenario.trajectory, build_dir=build_dir)
    assert regenerated.library.path != parametric.library.path
    at_run_time = parametric.with_parameters(payload_mass=mass, payload_position=position, m2=1.0)
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 300)
    want = regenerated.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    assert relative_difference(at_run_time.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), want) <= 1e-12
    # the controller of the payload robot, on the parametric library, carries its payload into p
    assert relative_difference(mm.CompiledController(controller, scenario.trajectory, parametric.library)
                               .torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), want) <= 1e-12


@pytest.mark.slow
def test_payload_statics_by_hand(parametric, scenario):
    """At rest on the desired output (no acceleration asked), f_2 carries the weights of links 2
    and 3 and the payload, τ_3 their moments about the θ3 axis: g (m3 l3/2 + m_L (l3 + x_L)) cos θ3
    for a payload x_L along link 3 (θ3 measured up from horizontal)."""
    P, g, m_L, x_L = scenario.robot.params, 9.81, 0.7, 0.05
    q = scenario.q0.copy()
    q[7] = theta3 = -0.6
    y = np.array(scenario.controller.outputs.functions["y"](q)).ravel()
    u = parametric.with_parameters(payload_mass=m_L, payload_position=(x_L, 0.0, 0.0)).torque(
        q, np.zeros(5), y, np.zeros(5), np.zeros(5))
    assert u[3] == pytest.approx((P.m2 + P.m3 + m_L) * g, rel=1e-12)
    assert u[4] == pytest.approx(g * (P.m3 * P.l3 / 2 + m_L * (P.l3 + x_L)) * np.cos(theta3), rel=1e-12)


@pytest.mark.slow
def test_a_parameter_row_per_state(parametric, scenario, rng):
    """A Monte Carlo over payloads through one library: row i with its own p equals one call each."""
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 60)
    masses = rng.uniform(0.0, 2.0, Q.shape[0])
    P = np.array([parametric.parameters.vector(payload_mass=m) for m in masses])
    U = parametric.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT, P=P)
    for k in range(0, Q.shape[0], 7):
        np.testing.assert_array_equal(U[k], parametric.with_parameters(payload_mass=masses[k]).torque(
            Q[k], Z[k], YD[k], YD_DOT[k], YD_DDOT[k]))
    P[5, 0] = -1.0
    with pytest.raises(ValueError, match=r"payload_mass must be >= 0.*row 5"):
        parametric.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT, P=P)


def test_bad_gains_are_refused_in_c_and_in_python(compiled, scenario):
    f, dp = compiled.library.functions, ctypes.POINTER(ctypes.c_double)
    yd = [np.ascontiguousarray(v) for v in scenario.trajectory(0.0)]
    args = [np.ascontiguousarray(scenario.q0), np.zeros(5), *yd]
    names = compiled.parameters.names
    for entry, value in (("Kp_X", -100.0), ("Kd_z_p", 0.0), ("Kp_y_p", np.nan), ("threshold_arm", np.inf)):
        p = compiled.p.copy()
        p[names.index(entry)] = value
        u = np.full(5, 7.0)
        status = f["control"](*(a.ctypes.data_as(dp) for a in args), p.ctypes.data_as(dp), u.ctypes.data_as(dp), None)
        bad = ctypes.c_int(-1)
        assert status == f["check_parameters"](p.ctypes.data_as(dp), ctypes.byref(bad)) == mm.c_api.STATUS["BAD_PARAMETER"]
        assert names[bad.value] == entry and np.all(u == 7.0)  # u untouched
        with pytest.raises(ValueError, match=entry):
            compiled.with_parameters(**{entry: value})
        with pytest.raises(ValueError, match=entry):
            compiled.torque_batch(scenario.q0[None], np.zeros((1, 5)), *(v[None] for v in yd), P=p)


def test_c_api_status_codes(compiled):
    f, dp = compiled.library.functions, ctypes.POINTER(ctypes.c_double)
    buf = lambda n: np.zeros(n).ctypes.data_as(dp)  # noqa: E731
    p = compiled.p.ctypes.data_as(dp)
    assert f["control"](None, buf(5), buf(5), buf(5), buf(5), p, buf(5), None) == mm.c_api.STATUS["BAD_ARGUMENT"]
    nan = np.full(8, np.nan)
    status = f["control"](nan.ctypes.data_as(dp), buf(5), buf(5), buf(5), buf(5), p, buf(5), None)
    assert status == mm.c_api.STATUS["NONFINITE_INPUT"]
    assert f["law_batch"](-1, *([None] * 6), 0, None, None, None) == -mm.c_api.STATUS["BAD_ARGUMENT"]
    assert f["margins_batch"](0, None, None, None, None, None) == 0
    assert f["dets_batch"](-1, None, None, None) == mm.c_api.STATUS["BAD_ARGUMENT"]
    assert f["parameter_name"](compiled.parameters.size) is None
    assert [f["parameter_name"](i).decode() for i in range(compiled.parameters.size)] == list(compiled.parameters.names)
    x = np.r_[compiled.interface["probe"]["q"], compiled.interface["probe"]["z"]]
    for h in (0.0, -1e-3, np.nan):
        assert f["plant_step"](x.ctypes.data_as(dp), buf(5), p, h, buf(13)) == mm.c_api.STATUS["BAD_ARGUMENT"]


# ------------------------------------------------------------------ errors through ctypes

def test_singular_and_bad_input_through_ctypes(compiled, scenario):
    q = scenario.q0.copy()
    q[7] = 0.0  # θ3 = 0
    yd = scenario.trajectory(0.0)
    with pytest.raises(mm.SingularConfigurationError, match="arm") as info:
        compiled.torque(q, scenario.z0, *yd)
    assert info.value.condition == "arm" and info.value.threshold == scenario.controller.thresholds[1]
    assert info.value.unit == "m" and "θ3" in str(info.value)
    Q = np.tile(scenario.q0, (4, 1))
    Q[2] = q
    with pytest.raises(mm.SingularConfigurationError, match="row 2") as info:
        compiled.torque_batch(Q, np.zeros((4, 5)), *(np.tile(v, (4, 1)) for v in yd))
    assert info.value.row == 2
    for bad in (np.zeros(7), [np.nan] * 8, "junk", None, np.zeros((8, 1, 1))):
        with pytest.raises(ValueError, match="q"):
            compiled.torque(bad, scenario.z0, *yd)
    with pytest.raises(ValueError, match="Z"):
        compiled.torque_batch(Q, np.zeros((3, 5)), *(np.tile(v, (4, 1)) for v in yd))
    Z = np.zeros((4, 5))
    Z[1, 3] = np.nan  # checked in C; the message still names the argument, row and column
    with pytest.raises(ValueError, match="Z must be finite: row 1, column 3"):
        compiled.torque_batch(np.tile(scenario.q0, (4, 1)), Z, *(np.tile(v, (4, 1)) for v in yd))
    Qbad = np.tile(scenario.q0, (6, 1))
    Qbad[4, 0] = -np.inf
    with pytest.raises(ValueError, match="Q must be finite: row 4, column 0"):
        compiled.margins_batch(Qbad, sigma_min=False)
    fortran = np.asfortranarray(np.tile(scenario.q0, (5, 1)))
    np.testing.assert_array_equal(compiled.margins_batch(fortran)["det_Phi_m"],
                                  compiled.margins_batch(np.ascontiguousarray(fortran))["det_Phi_m"])


def test_the_singular_guard_just_below_and_above_the_threshold(compiled, scenario):
    """Deterministic: the arm margin √(l3 |sin θ3| (l2 + l3 cos θ3)) a hair on each side of 0.01 m."""
    P, threshold = scenario.robot.params, scenario.controller.thresholds[1]
    theta3 = -np.arcsin(threshold ** 2 / (P.l3 * (P.l2 + P.l3)))  # ≈ the threshold (cos θ3 ≈ 1)
    yd = scenario.trajectory(0.0)
    for factor, singular in ((0.999, True), (1.001, False)):
        q = scenario.q0.copy()
        q[7] = factor * theta3
        margin = compiled.conditions_batch(np.r_[q, scenario.z0][None])[0, 1]
        assert (abs(margin) < threshold) == singular
        if singular:
            with pytest.raises(mm.SingularConfigurationError, match="arm"):
                compiled.torque(q, scenario.z0, *yd)
        else:
            np.testing.assert_allclose(compiled.torque(q, scenario.z0, *yd),
                                       scenario.controller.torque(q, scenario.z0, *yd), rtol=1e-9)


def test_overflowing_inputs_raise_through_ctypes(compiled, scenario):
    yd = scenario.trajectory(0.0)
    with pytest.raises(mm.NonFiniteResultError):
        compiled.torque(scenario.q0, scenario.z0 + 1e200, *yd)
    with pytest.raises(mm.NonFiniteResultError, match="row 0"):
        compiled.torque_batch(scenario.q0[None], scenario.z0[None] + 1e200, *(v[None] for v in yd))


def test_api_refuses_fast_math(tmp_path):
    run = subprocess.run(["cc", "-ffast-math", "-c", f"-I{SRC}", "-o", str(tmp_path / "api.o"),
                          str(SRC / "rtr_unicycle_api.c")], capture_output=True, text=True)
    assert run.returncode != 0 and "-ffast-math" in run.stderr


# ------------------------------------------------------------------ the compiled closed loop

@pytest.mark.slow
def test_compiled_trajectory_matches_variable_step(compiled, scenario):
    result = compiled.simulate(scenario.q0, scenario.z0)
    reference = scenario.run()
    assert result.completed and result.method == "compiled_rk4"
    assert result.t.size == reference.t.size
    np.testing.assert_allclose(result.t, reference.t, atol=1e-9)
    assert np.abs(result.q - reference.q).max() < 1e-7
    assert np.abs(result.e - result.closed_form(100, 100)).max() < 2e-8


@pytest.mark.slow
def test_compiled_trajectory_is_the_python_rk4_on_an_exact_time_grid(compiled, scenario):
    result = compiled.simulate(scenario.q0, scenario.z0)
    python = scenario.run(method="rk4", dt=1e-3)
    np.testing.assert_array_equal(result.t, 1e-3 * np.arange(10001))  # t0 + k dt, not summed
    np.testing.assert_allclose(result.q, python.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(result.u, python.u, rtol=1e-10, atol=1e-9)
    decimated = compiled.simulate(scenario.q0, scenario.z0, output_dt=0.25)
    np.testing.assert_array_equal(decimated.q, result.q[::250])


@pytest.mark.slow
@pytest.mark.parametrize("delay, predictor", [(0, None), (1, None), (2, "mid"), (0, "end")])
def test_compiled_and_python_sampled_loops_agree(compiled, scenario, delay, predictor):
    s = mm.paper_scenario(t_final=2.0)
    python = s.run(method="rk4", dt=1e-3, control_period=1e-3, delay=delay, predictor=predictor)
    c = compiled.simulate(s.q0, s.z0, t_final=2.0, control_period=1e-3, delay=delay, predictor=predictor)
    assert c.method == "compiled_sampled_rk4" and c.completed and python.completed
    np.testing.assert_allclose(c.q, python.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.u, python.u, rtol=1e-9, atol=1e-9)
    coarse = compiled.simulate(s.q0, s.z0, t_final=2.0, control_period=5e-3, delay=delay, predictor=predictor)
    python = s.run(method="rk4", dt=1e-3, control_period=5e-3, delay=delay, predictor=predictor)
    np.testing.assert_allclose(coarse.q, python.q, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_compiled_sampled_divergence_is_an_event_like_python(compiled, scenario):
    s = mm.paper_scenario(t_final=2.0, actuator_limits=None)  # the compiled loop: no refused limits
    python = s.run(method="rk4", dt=1e-3, control_period=1e-2, delay=1)
    c = compiled.simulate(s.q0, s.z0, t_final=2.0, control_period=1e-2, delay=1)
    assert not c.completed and c.event.condition == python.event.condition
    assert c.event.time == pytest.approx(python.event.time, abs=1e-12) and c.t.size == python.t.size


def test_compiled_simulation_refuses_a_singular_start(compiled, scenario):
    for theta3 in (-0.0005, 0.0):  # lever arm √(l3 |sin θ3| ρ) = 7.1e-3 m and 0, below 0.01 m
        q = scenario.q0.copy()
        q[7] = theta3
        for period in (None, 1e-3):
            with pytest.raises(mm.SingularConfigurationError, match="arm") as info:
                compiled.simulate(q, scenario.z0, control_period=period)
            assert info.value.time == 0.0


@pytest.mark.slow
def test_compiled_simulation_stops_at_singularity(build_dir):
    import casadi as ca
    scenario = mm.paper_scenario(actuator_limits=None)  # the compiled loop: no refused limits
    t = ca.SX.sym("t")
    towards_axle = mm.DesiredTrajectory(t, ca.vertcat(0.2 - 0.1 * t, 0.3, 0.2 - 0.1 * t, 0.3, 0.0))
    compiled = mm.compile_controller(scenario.controller, towards_axle, build_dir=build_dir)
    result = compiled.simulate(scenario.q0, scenario.z0, t_final=3.0)
    python = mm.simulate(scenario.robot, scenario.controller, towards_axle, 3.0, scenario.q0, scenario.z0,
                         preflight=False)
    assert result.event.condition == python.event.condition == "platform"
    assert abs(result.event.time - python.event.time) <= 2e-3
    b = scenario.robot.params.b
    assert np.all(np.isfinite(result.q)) and np.all(np.abs(result.det_Phi_m) * b / 2 >= 0.02)


def test_simulate_validates_its_grid(compiled, scenario):
    for kwargs, name in ((dict(dt=0.0), "dt"), (dict(t_final=-1.0), "t_final"), (dict(dt=float("nan")), "dt"),
                         (dict(control_period=3e-4), "multiples"), (dict(delay=1), "control_period"),
                         (dict(control_period=1e-3, delay=codegen.MAX_DELAY + 1), "delay"),
                         (dict(control_period=1e-3, predictor="late"), "predictor"),
                         (dict(output_dt=1.5e-3), "output_dt")):
        with pytest.raises(ValueError, match=name):
            compiled.simulate(scenario.q0, scenario.z0, **kwargs)


_LONG_RUN = """
import resource, sys, time, numpy as np, mm_casadi as mm
s = mm.paper_scenario()
cc = mm.CompiledController.from_build(sys.argv[1])
cc.simulate(s.q0, s.z0, t_final=1.0)  # warm: first call, buffers, imports
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
run = cc.simulate(s.q0, s.z0, t_final=1000.0, dt=1e-3, control_period=1e-3, output_dt=1.0)
seconds = time.perf_counter() - start
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    cc.simulate(s.q0, s.z0, t_final=1e6, dt=1e-6)
    refused = "no"
except ValueError as exc:
    refused = str(exc)
print(run.completed, run.t.size, float(np.abs(run.e[-1]).max()), before, after,
      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, seconds)
print(refused)
"""


@pytest.mark.slow
def test_a_1000_s_run_has_bounded_memory_and_an_oversized_one_is_refused(compiled):
    """Peak RSS (KiB) of the process grows by less than 20 MB over a 1,000 s run at 1 kHz (1e6
    RK4 steps, 1,001 output rows), and a 1e12-row request is refused before any allocation."""
    child = subprocess.run([sys.executable, "-c", _LONG_RUN, str(compiled.library.path)],
                           capture_output=True, text=True, timeout=600)
    assert child.returncode == 0, child.stderr[-3000:]
    first, refusal = child.stdout.strip().splitlines()
    completed, rows, final_error, before, after, end, _ = first.split()
    assert completed == "True" and int(rows) == 1001 and float(final_error) < 1e-4  # measured 1.3e-5 (the hold)
    assert int(after) - int(before) < 20_000 and int(end) == int(after)
    assert "1,000,000,000,001 rows" in refusal and "output_dt" in refusal


# ------------------------------------------------------------------ the self-describing build

def test_the_manifest_describes_signals_units_parameters_and_policy(compiled, scenario):
    manifest = compiled.library.manifest
    interface = manifest["interface"]
    assert interface["dimensions"] == {"nq": 8, "nz": 5, "ny": 5, "nx": 13, "np": 12, "n_conditions": 2,
                                       "n_model_parameters": 0, "max_delay": codegen.MAX_DELAY,
                                       "n_state": 0, "n_terms": 3}
    signals = interface["signals"]
    units = dict(zip(signals["q"]["names"] + signals["z"]["names"] + signals["u"]["names"],
                     signals["q"]["units"] + signals["z"]["units"] + signals["u"]["units"]))
    assert units["theta2"] == "m" and units["theta3"] == "rad" and units["x"] == "m"
    assert units["eta1"] == "m/s" and units["dtheta2"] == "m/s" and units["f_2"] == "N" and units["tau_R"] == "N m"
    r = scenario.robot.params.r
    assert signals["z"]["conventions"][0] == f"eta1 = {r / 2:.12g} d(phi_R)/dt"  # η = r φ̇ / 2
    assert signals["y"]["names"] == list(scenario.controller.outputs.labels)
    np.testing.assert_array_equal(interface["parameters"]["defaults"],
                                  np.r_[scenario.controller.Kp, scenario.controller.Kd, scenario.controller.thresholds])
    assert interface["regularity_policy"]["conditions"] == ["platform", "arm"]
    assert interface["regularity_policy"]["threshold_parameters"] == ["threshold_platform", "threshold_arm"]
    assert manifest["casadi_version"] == interface["casadi_version"] and manifest["flags"] == list(codegen.DEFAULT_FLAGS)
    header = (SRC / "rtr_unicycle_api.h").read_text()
    for text in ("theta2 [m]", "f_2 [N]", "eta1 = 0.04 d(phi_R)/dt", "threshold_arm = 0.01 [m]", "SINGULAR_PHI_R"):
        assert text in header


def test_from_build_loads_without_the_model_and_close_unloads(compiled, scenario):
    loaded = mm.CompiledController.from_build(compiled.library.path)
    assert loaded.controller is None and loaded.library is not compiled.library
    yd = scenario.trajectory(0.3)
    np.testing.assert_array_equal(loaded.torque(scenario.q0, scenario.z0, *yd),
                                  compiled.torque(scenario.q0, scenario.z0, *yd))
    run = loaded.simulate(scenario.q0, scenario.z0, t_final=0.5)
    assert run.completed and run.q_names == scenario.robot.q_names
    with loaded:
        pass
    assert loaded.library.closed
    for call in (lambda: loaded.torque(scenario.q0, scenario.z0, *yd),
                 lambda: loaded.margins_batch(scenario.q0[None]),
                 lambda: loaded.simulate(scenario.q0, scenario.z0, t_final=0.5)):
        with pytest.raises(mm.LibraryError, match="closed"):
            call()
    assert compiled.torque(scenario.q0, scenario.z0, *yd).shape == (5,)  # the other handle still works


def _copy(compiled, tmp_path, name="copy"):
    copy = tmp_path / name
    shutil.copytree(compiled.library.path, copy)
    return copy, json.loads((copy / "manifest.json").read_text())


def test_edited_manifest_is_refused(compiled, tmp_path):
    for edit, message in ((lambda m: m["interface"]["dimensions"].update(nq=9), "interface differs"),
                          (lambda m: m.update(flags=["-O0"]), "content hash differs"),
                          (lambda m: m["interface"]["parameters"]["defaults"].__setitem__(0, 4.0), "interface differs"),
                          (lambda m: m.update(casadi_version="3.0.0"), "content hash differs")):
        copy, manifest = _copy(compiled, tmp_path, f"copy{len(list(tmp_path.iterdir()))}")
        edit(manifest)
        (copy / "manifest.json").write_text(json.dumps(manifest))
        with pytest.raises(mm.LibraryError, match=f"manifest.json was edited: its {message}"):
            mm.CompiledController.from_build(copy)


@pytest.mark.slow
def test_swapped_truncated_and_foreign_libraries_are_refused(compiled, parametric, tmp_path):
    copy, manifest = _copy(compiled, tmp_path)
    library = copy / manifest["library"]
    shutil.copy2(parametric.library.path / parametric.library.manifest["library"], library)  # swapped
    with pytest.raises(mm.LibraryError, match=f"{manifest['library']} is missing, truncated or modified"):
        codegen.load(copy)
    library.write_bytes(b"\0" * 100)
    with pytest.raises(mm.LibraryError, match="truncated or modified"):
        codegen.load(copy)
    with pytest.raises(mm.LibraryError, match="expected 'other'"):
        codegen.load(compiled.library.path, expected_name="other")
    (copy / "manifest.json").unlink()
    with pytest.raises(mm.LibraryError, match="manifest"):
        codegen.load(copy)


def test_another_casadi_is_refused(compiled, monkeypatch):
    built_with = codegen.ca.__version__
    monkeypatch.setattr(codegen.ca, "__version__", "3.0.0")
    with pytest.raises(mm.LibraryError, match=f"built with CasADi {built_with}, this is 3.0.0"):
        codegen.load(compiled.library.path)


@pytest.mark.slow
def test_wrong_sizes_are_refused_at_load(scenario, tmp_path):
    """A build whose (consistently hashed) description says other sizes than the binary exports."""
    generated = codegen.generate(scenario.controller, scenario.trajectory, tmp_path / "src")
    description = tmp_path / "src" / "rtr_unicycle_interface.json"
    interface = json.loads(description.read_text())
    interface["dimensions"]["nz"] = 6
    description.write_text(json.dumps(interface))
    wrong = codegen.GeneratedCode(generated.name, generated.directory, generated.files, generated.functions, interface)
    with pytest.raises(mm.LibraryError, match="exports nz = 5, its manifest says 6"):
        codegen.load(codegen.build(wrong, tmp_path / "builds"))
    interface["dimensions"]["nz"] = 5
    interface["functions"]["law"]["inputs"]["p"] = [13, 1]
    description.write_text(json.dumps(interface))
    with pytest.raises(mm.LibraryError, match=r"rtr_unicycle_law has input shapes .* in the library"):
        codegen.load(codegen.build(wrong, tmp_path / "builds"))


def test_mismatched_controller_and_library_are_refused(compiled, scenario, build_dir):
    other = mm.paper_scenario(a=0.25, actuator_limits=None)  # the library's (unlimited) policy, other a
    with pytest.raises(mm.LibraryError, match="differs from the controller's at the probe state"):
        mm.CompiledController(other.controller, other.trajectory, compiled.library)
    robot = mm.paper_robot(actuator_limits=None)
    yy = mm.DecouplingController(robot, mm.yamamoto_yun_outputs(robot, [np.pi / 2, 0.2, -np.pi / 2]), 100, 100)
    with pytest.raises(mm.LibraryError, match="differ in y"):
        mm.CompiledController(yy, scenario.trajectory, compiled.library)


@pytest.mark.slow
def test_reuse_is_keyed_by_content(compiled, scenario, paper_build_dir):
    build_dir = paper_build_dir
    builds = sorted(p.name for p in build_dir.iterdir() if not p.name.startswith("."))
    library = compiled.library.path / compiled.library.manifest["library"]
    mtime = library.stat().st_mtime_ns
    again = mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=build_dir)
    assert again.library.path == compiled.library.path and library.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in build_dir.iterdir() if not p.name.startswith(".")) == builds
    other = mm.paper_scenario(a=0.25)
    changed = mm.compile_controller(other.controller, other.trajectory, build_dir=build_dir)
    assert changed.library.path != compiled.library.path
    yd = scenario.trajectory(0.4)
    u_old, u_new = compiled.torque(scenario.q0, scenario.z0, *yd), changed.torque(other.q0, other.z0, *yd)
    np.testing.assert_allclose(u_new, other.controller.torque(other.q0, other.z0, *yd), rtol=1e-12)
    assert np.abs(u_new - u_old).max() > 1e-3  # two robots in one build dir and one process never mix
    with pytest.raises(mm.LibraryError, match="stale"):
        codegen.load(compiled.library.path, expected_key=changed.library.manifest["key"])


@pytest.mark.slow
def test_build_repairs_a_corrupt_library(scenario, tmp_path):
    generated = codegen.generate(scenario.controller, scenario.trajectory, tmp_path / "src")
    target = codegen.build(generated, tmp_path / "builds")
    old_library = codegen.verify(target)["library"]
    (target / old_library).write_bytes(b"\0" * 100)
    assert codegen.build(generated, tmp_path / "builds") == target
    manifest = codegen.verify(target, expected_key=codegen.build_key(generated))  # verified again
    assert manifest["library"] != old_library  # a new file name: the loader cannot serve the old one
    (target / f"{generated.name}_api.c").write_text("/* edited */")
    with pytest.raises(mm.LibraryError, match="api.c is missing, truncated or modified"):
        codegen.verify(target)


_BUILD_IN_CHILD = """
import sys, numpy as np, mm_casadi as mm
s = mm.paper_scenario()
cc = mm.compile_controller(s.controller, s.trajectory, build_dir=sys.argv[1])
print(repr(cc.torque(s.q0, s.z0, *s.trajectory(0.1)).tolist()))
"""


@pytest.mark.slow
def test_concurrent_processes_building_one_key_all_succeed(tmp_path):
    children = [subprocess.Popen([sys.executable, "-c", _BUILD_IN_CHILD, str(tmp_path)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    results = [child.communicate(timeout=300) for child in children]
    assert all(child.returncode == 0 for child in children), [err[-2000:] for _, err in results]
    assert len({out for out, _ in results}) == 1
    builds = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
    assert len(builds) == 1 and not any(p.name.startswith(".") for p in tmp_path.iterdir())


@needs_pinned_casadi
def test_committed_codegen_is_current(tmp_path):
    preset = mm.paper_scenario()  # what `make codegen` generates: the preset with its actuator limits
    generated = codegen.generate(preset.controller, preset.trajectory, tmp_path)
    assert "CMakeLists.txt" in generated.files and "rtr_unicycle_interface.json" in generated.files
    for name in generated.files:
        committed = SRC / name
        assert committed.read_bytes() == (tmp_path / name).read_bytes(), (
            f"codegen/{name} is stale: run `make codegen` and commit")


# ------------------------------------------------------------------ plain C and C++

@pytest.fixture(scope="module")
def c_build(tmp_path_factory):
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("make and cc are needed for the plain-C build")
    out = tmp_path_factory.mktemp("c_build")
    subprocess.run(["make", "-C", str(REPO / "c_build"), f"OUT={out}", "WERROR=-Werror", "all"], check=True,
                   capture_output=True, text=True)
    return out


def final_errors(stdout):
    return np.array([float(line.split()[2]) for line in stdout.splitlines() if line.startswith("final_error")])


@pytest.mark.slow
def test_plain_c_sampled_loop_prints_the_python_final_errors(c_build):
    for args, period, delay in (([], 1e-3, 0), (["--period", "0.005", "--delay", "1", "--t-final", "4"], 5e-3, 1)):
        run = subprocess.run([str(c_build / "example"), *args], capture_output=True, text=True, check=True)
        s = mm.paper_scenario(t_final=10.0 if not args else 4.0)
        python = s.run(method="rk4", dt=1e-3, control_period=period, delay=delay)
        np.testing.assert_allclose(final_errors(run.stdout), python.e[-1], rtol=1e-9, atol=1e-15)
    assert (c_build / "librtr_unicycle.so").stat().st_size > 10_000


@pytest.mark.slow
def test_plain_c_example_runs_the_extended_law_of_a_car_like_build(tmp_path):
    """The same example_main.c on another build: the car-like example's extended law (a law with a
    state, NXI = 4, the jerk among its terms), generated by `mm-casadi codegen --scenario` and built
    by c_build with MODEL=rtr_car; its sampled loop (ξ += T ξ̇ once per period) prints Python's final
    errors (measured 4.9e-15 m apart over 2 s); without --x0 it refuses (no default start)."""
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("make and cc are needed for the plain-C build")
    from mm_casadi.cli import main as cli

    assert cli(["codegen", "--scenario", str(REPO / "examples" / "car_like.toml"), "--out", str(tmp_path)]) == 0
    subprocess.run(["make", "-C", str(REPO / "c_build"), "MODEL=rtr_car", f"SRC={tmp_path}", f"OUT={tmp_path / 'out'}",
                    "WERROR=-Werror", "all"], check=True, capture_output=True, text=True)
    car = mm.load_scenario(REPO / "examples" / "car_like.toml").scenario
    x0 = ",".join(repr(float(v)) for v in np.r_[car.q0, car.z0, np.zeros(car.controller.n_state)])
    example = str(tmp_path / "out" / "example")
    for args, period, delay in (([], 1e-3, 0), (["--period", "0.005", "--delay", "1"], 5e-3, 1)):
        run = subprocess.run([example, "--x0", x0, "--t-final", "2", *args], capture_output=True, text=True, check=True)
        python = mm.simulate(car.robot, car.controller, car.trajectory, 2.0, car.q0, car.z0, method="rk4", dt=1e-3,
                             control_period=period, delay=delay)
        np.testing.assert_allclose(final_errors(run.stdout), python.e[-1], rtol=1e-9, atol=1e-12)
    for args in ([], ["--x0", "1,2,3"], ["--x0", x0 + ",0"], ["--x0", x0.replace(",", ",,", 1)]):
        run = subprocess.run([example, *args], capture_output=True, text=True)
        assert run.returncode == 2 and "usage" in run.stderr and not run.stdout, args


@pytest.mark.slow
def test_plain_c_example_refuses_bad_arguments(c_build):
    for args in (["--bench", "-5"], ["--bench", "0"], ["--bench", "12x"], ["--bench"], ["--frobnicate"],
                 ["--period", "0"], ["--period", "0.0015"], ["--delay", "-1"], ["--t-final", "nan"], ["extra"]):
        run = subprocess.run([str(c_build / "example"), *args], capture_output=True, text=True)
        assert run.returncode == 2 and "usage" in run.stderr and not run.stdout, args
    bench = subprocess.run([str(c_build / "example"), "--bench", "2000"], capture_output=True, text=True, check=True)
    assert float(bench.stdout.split()[1]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("std", ["c99", "c11"])
def test_c_sources_build_in_strict_iso_modes(tmp_path, std):
    flags = ["cc", f"-std={std}", "-pedantic", "-Wall", "-Werror", "-O1", f"-I{SRC}", "-c"]
    for source, extra in (("rtr_unicycle.c", []), ("rtr_unicycle_api.c", ["-Wextra"]), ("mm_runtime.c", ["-Wextra"]),
                          ("example_main.c", ["-Wextra"])):
        run = subprocess.run(flags + extra + ["-o", str(tmp_path / f"{source}.o"), str(SRC / source)],
                             capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
    link = subprocess.run(["cc", "-o", str(tmp_path / "example"), *map(str, tmp_path.glob("*.o")), "-lm"],
                          capture_output=True, text=True)
    assert link.returncode == 0, link.stderr
    run = subprocess.run([str(tmp_path / "example"), "--t-final", "0.5"], capture_output=True, text=True, check=True)
    assert len(final_errors(run.stdout)) == 5


@pytest.mark.slow
def test_plain_c_example_clean_under_sanitizers(tmp_path):
    probe = subprocess.run(["cc", "-fsanitize=address,undefined", "-x", "c", "-", "-o", str(tmp_path / "p")],
                           input="int main(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0 or subprocess.run([str(tmp_path / "p")]).returncode != 0:
        pytest.skip("compiler has no working address/undefined sanitizers")
    run = subprocess.run(["make", "-C", str(REPO / "c_build"), f"OUT={tmp_path}", "WERROR=-Werror", "sanitize"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "final_error 5" in run.stdout and "runtime error" not in run.stderr


@pytest.mark.slow
def test_the_c_api_allocates_nothing(tmp_path):
    binary = tmp_path / "no_heap"
    build = subprocess.run(["cc", "-O2", "-Wall", "-Werror", f"-I{SRC}", "-o", str(binary),
                            str(REPO / "tests" / "c" / "no_heap.c"), str(SRC / "rtr_unicycle.c"),
                            str(SRC / "rtr_unicycle_api.c"), str(SRC / "mm_runtime.c"), "-lm",
                            "-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc"], capture_output=True, text=True)
    if build.returncode != 0 and "wrap" in build.stderr:
        pytest.skip("linker without --wrap")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=True)
    counts = dict(line.split() for line in run.stdout.splitlines())
    assert counts["allocations"] == "0"  # control, law_batch and a sampled simulate with a predictor
    assert counts["control_allocations"] == "1"  # the counter does see an allocation


@pytest.mark.slow
def test_a_cpp_program_finds_and_links_the_controller_with_cmake(tmp_path, compiled, scenario):
    if shutil.which("cmake") is None or shutil.which("c++") is None:
        pytest.skip("cmake and a C++ compiler are needed")
    prefix, env = tmp_path / "prefix", dict(os.environ, CMAKE_BUILD_PARALLEL_LEVEL="2")
    steps = [["cmake", "-S", str(SRC), "-B", str(tmp_path / "lib"), "-DCMAKE_BUILD_TYPE=Release"],
             ["cmake", "--build", str(tmp_path / "lib")],
             ["cmake", "--install", str(tmp_path / "lib"), "--prefix", str(prefix)],
             ["cmake", "-S", str(REPO / "tests" / "c" / "consumer"), "-B", str(tmp_path / "app"),
              f"-DCMAKE_PREFIX_PATH={prefix}"],
             ["cmake", "--build", str(tmp_path / "app")]]
    for step in steps:
        run = subprocess.run(step, capture_output=True, text=True, env=env)
        assert run.returncode == 0, f"{' '.join(step)}:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    run = subprocess.run([str(tmp_path / "app" / "consumer")], capture_output=True, text=True, check=True)
    lines = run.stdout.splitlines()
    yd = scenario.trajectory(0.3)
    np.testing.assert_allclose([float(v) for v in lines[0].split()[1:]],
                               scenario.controller.torque(scenario.q0, scenario.z0, *yd), rtol=1e-12)
    np.testing.assert_allclose([float(v) for v in lines[1].split()[1:]],
                               compiled.with_parameters(Kp=4.0).torque(scenario.q0, scenario.z0, *yd), rtol=1e-12)
    assert lines[2] == f"negative_gain {mm.c_api.STATUS['BAD_PARAMETER']} {mm.c_api.STATUS['BAD_PARAMETER']} Kp_X"
    assert (prefix / "share" / "rtr_unicycle" / "rtr_unicycle_interface.json").is_file()
    if shutil.which("pkg-config"):
        pc = subprocess.run(["pkg-config", "--cflags", "--libs", "rtr_unicycle"], capture_output=True, text=True,
                            env=dict(env, PKG_CONFIG_PATH=str(prefix / "lib" / "pkgconfig")), check=True)
        build = subprocess.run(["c++", "-std=c++17", "-o", str(tmp_path / "pc_consumer"),
                                str(REPO / "tests" / "c" / "consumer" / "consumer.cpp"), *pc.stdout.split(),
                                f"-Wl,-rpath,{prefix / 'lib'}"], capture_output=True, text=True)
        assert build.returncode == 0, build.stderr
        again = subprocess.run([str(tmp_path / "pc_consumer")], capture_output=True, text=True, check=True)
        assert again.stdout == run.stdout


# ------------------------------------------------------------------ one interface, two descriptions

_C_TYPES = {"double*": "pointer", "int*": "pointer", "long*": "pointer", "char*": "char_p", "double": "c_double",
            "long": "c_long", "int": "c_int", "void": None}


def _kind(ctype):
    """A ctypes type as the header's C type would be written (pointers alike: some are passed as addresses)."""
    if ctype is None:
        return None
    if ctype is ctypes.c_char_p:
        return "char_p"
    if ctype is ctypes.c_void_p or hasattr(ctype, "_type_") and isinstance(ctype._type_, type):
        return "pointer"
    return ctype.__name__


def test_the_ctypes_signatures_are_parsed_from_the_header_templates():
    """One description: the templates' prototypes (multi-line ones too) give restype and argtypes;
    the fast paths take addresses."""
    protos = mm.c_api.prototypes()
    assert protos["desired_terms"] == ("int", ["double", "double*"])
    assert protos["status_string"] == ("const char*", ["int"]) and protos["default_parameters"] == ("void", ["double*"])
    assert len(protos["simulate"][1]) == 16 and protos["simulate"][1][:3] == ["const double*", "double", "double"]
    sig = mm.c_api._SIGNATURES
    assert sig["law_batch"][0] is ctypes.c_long and sig["plant_step"][1][3] is ctypes.c_double
    assert sig["control_packed"][1] == [ctypes.c_void_p] * 3 and sig["rhs"][1][0] is ctypes.c_double
    assert set(sig) == set(protos) | {"casadi_int_size", "casadi_real_size"}


def test_the_header_prototypes_agree_with_the_ctypes_signatures():
    # the ctypes signatures are parsed from the header templates (c_api.prototypes); here the
    # rendered header, read with another parser: every entry point bound through ctypes is declared
    # in it (or CasADi's) with the same return type and argument types, and every function it
    # declares is bound
    import re
    text = (SRC / "rtr_unicycle_api.h").read_text() + (SRC / "rtr_unicycle.h").read_text()
    prototypes = {}
    for ret, name, args in re.findall(r"^(?:CASADI_SYMBOL_EXPORT )?((?:const )?\w+\*?) rtr_unicycle_(\w+)\(([^)]*)\);",
                                      text, flags=re.M):
        kinds = [] if args.strip() in ("", "void") else [
            _C_TYPES.get(re.sub(r"\s+", "", re.sub(r"\bconst\b|\w+$", "", a.strip())), "other") for a in args.split(",")]
        prototypes[name] = (_C_TYPES.get(ret.replace("const ", ""), "other"), kinds)
    for key, (restype, argtypes) in mm.c_api._SIGNATURES.items():
        assert key in prototypes, key
        assert prototypes[key] == (_kind(restype), [_kind(a) for a in argtypes]), key
    api = (SRC / "rtr_unicycle_api.h").read_text()
    unbound = {k for k in prototypes if f"rtr_unicycle_{k}(" in api} - set(mm.c_api._SIGNATURES)
    assert not unbound, unbound


def test_one_singular_status_names_its_condition(compiled, scenario):
    f, dp = compiled.library.functions, ctypes.POINTER(ctypes.c_double)
    assert f["api_version"]() == mm.c_api.API_VERSION == 2
    for key, (code, meaning) in mm.c_api.STATUS_CODES.items():
        assert f["status_string"](code).decode() == f"{key}: {meaning}"
    assert f["status_string"](8) == f["status_string"](-1) == b"unknown status"  # 8: version 1's SINGULAR_OTHER
    assert mm.c_api.STATUS["SINGULAR_PHI_M"] == mm.c_api.STATUS["SINGULAR_PHI_R"] == mm.c_api.STATUS["SINGULAR"]
    q = np.ascontiguousarray(scenario.q0.copy())
    q[7] = 0.0  # sin θ3 = 0: det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3) vanishes, the platform margin does not
    args = [np.ascontiguousarray(a) for a in (scenario.z0, *scenario.trajectory(0.3))]
    u, margins, p = np.empty(5), np.empty(compiled.ncond), np.ascontiguousarray(compiled.p)
    status = f["control"](q.ctypes.data_as(dp), *(a.ctypes.data_as(dp) for a in args), p.ctypes.data_as(dp),
                          u.ctypes.data_as(dp), margins.ctypes.data_as(dp))
    assert status == mm.c_api.STATUS["SINGULAR"]
    index = f["singular_condition"](margins.ctypes.data_as(dp), p.ctypes.data_as(dp))
    assert f["condition_name"](index) == b"arm" and f["condition_name"](compiled.ncond) is None
    assert f["singular_condition"](np.full(compiled.ncond, 1e3).ctypes.data_as(dp), p.ctypes.data_as(dp)) == -1
    with pytest.raises(mm.SingularConfigurationError, match="arm"):
        compiled.torque(q, *args)


@pytest.mark.slow
def test_plain_c_example_prints_its_usage_on_help(c_build):
    for flag in ("--help", "-h"):
        run = subprocess.run([str(c_build / "example"), flag], capture_output=True, text=True)
        assert run.returncode == 0 and "usage" in run.stdout and "--period" in run.stdout and not run.stderr


def test_the_runtime_is_model_independent_glue_calls_it_and_it_is_hidden(compiled):
    # integrators, SVD and checks live in mm_runtime.c (the same bytes for every model); the
    # model's API is glue around them; a model library does not export them (two in one process
    # cannot interpose each other's)
    for name in codegen.RUNTIME_FILES:
        text = (SRC / name).read_text()
        assert (compiled.library.path / name).read_text() == text
        assert "rtr_unicycle" not in text and "@" not in text
    api = (SRC / "rtr_unicycle_api.c").read_text()
    assert "DOP_A" not in api and "sweep < 60" not in api
    assert all(f in api for f in ("mm_rt_dop853_step", "mm_rt_rk4", "mm_rt_sigma_min", "mm_rt_all_finite"))
    with pytest.raises(AttributeError):
        compiled.library.cdll.mm_rt_rk4


def test_every_status_maps_to_a_typed_error_naming_the_model(compiled, scenario):
    # the status mapping (mm_casadi.compiled_status) of each code the C API returns
    code = mm.c_api.STATUS
    margins = np.array([1.0, 0.0])  # the arm's margin at 0: below its threshold
    expected = {"SINGULAR": (mm.SingularConfigurationError, "arm"), "BAD_PARAMETER": (ValueError, "parameters"),
                "NONFINITE_INPUT": (ValueError, "non-finite input"),
                "NONFINITE_OUTPUT": (mm.NonFiniteResultError, "non-finite torque"),
                "BAD_ARGUMENT": (mm.LibraryError, "BAD_ARGUMENT"), "EVAL_FAILED": (mm.LibraryError, "EVAL_FAILED"),
                "INTEGRATION_FAILED": (mm.LibraryError, "INTEGRATION_FAILED")}
    assert set(expected) == set(mm.c_api.STATUS_CODES) - {"OK", "LIMITED"}  # LIMITED: a success
    for key, (error, words) in expected.items():
        with pytest.raises(error, match=words) as caught:
            compiled._raise(code[key], margins)
        assert "rtr_unicycle" in str(caught.value)
    with pytest.raises(mm.LibraryError, match=r"status 8 \(unknown\)"):
        compiled._raise(8, margins)
