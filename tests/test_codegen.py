"""Generated C: parity with the CasADi Functions, keyed builds, stale/corrupt libraries, plain C."""
import ctypes
import json
import shutil
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import codegen
from conftest import random_state

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def scenario():
    return mm.paper_scenario()


@pytest.fixture(scope="module")
def compiled(scenario, build_dir):
    return mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=build_dir)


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


def test_law_parity_on_random_states(compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 1600)
    assert Q.shape[0] >= 1000
    want = np.asarray(scenario.controller.law.map(Q.shape[0])(Q.T, Z.T, YD.T, YD_DOT.T, YD_DDOT.T)).T
    got = compiled.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    rel = np.abs(got - want).max(axis=1) / np.abs(want).max(axis=1)
    assert rel.max() <= 1e-10
    for k in range(0, Q.shape[0], 97):
        one = compiled.torque(Q[k], Z[k], YD[k], YD_DOT[k], YD_DDOT[k])
        assert relative_difference(one, want[k]) <= 1e-10
        np.testing.assert_array_equal(one, got[k])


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


def test_compiled_trajectory_matches_variable_step(compiled, scenario):
    result = compiled.simulate(scenario.q0, scenario.z0)
    reference = scenario.run()
    assert result.completed and result.method == "compiled_rk4"
    assert result.t.size == reference.t.size
    np.testing.assert_allclose(result.t, reference.t, atol=1e-9)
    assert np.abs(result.q - reference.q).max() < 1e-6
    assert np.abs(result.z - reference.z).max() < 1e-6
    assert np.abs(result.e - result.closed_form(100, 100)).max() < 1e-6


def test_compiled_trajectory_is_the_python_rk4_on_an_exact_time_grid(compiled, scenario):
    result = compiled.simulate(scenario.q0, scenario.z0)
    python = scenario.run(method="rk4", dt=1e-3)
    np.testing.assert_array_equal(result.t, 1e-3 * np.arange(10001))  # t0 + k dt, not summed
    np.testing.assert_allclose(result.q, python.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(result.u, python.u, rtol=1e-10, atol=1e-9)


def test_reuse_is_keyed_by_content(compiled, scenario, build_dir):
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


def test_corrupt_foreign_and_version_mismatch_are_refused(compiled, scenario, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(compiled.library.path, copy)
    library = copy / compiled.library.manifest["library"]
    library.write_bytes(library.read_bytes()[: library.stat().st_size // 2])  # truncated
    with pytest.raises(mm.LibraryError, match="truncated or modified"):
        codegen.load(copy)
    with pytest.raises(mm.LibraryError, match="expected 'other'"):
        codegen.load(compiled.library.path, expected_name="other")
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["casadi_version"] = "3.0.0"
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(mm.LibraryError, match="CasADi 3.0.0"):
        codegen.load(copy)
    (copy / "manifest.json").unlink()
    with pytest.raises(mm.LibraryError, match="manifest"):
        codegen.load(copy)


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
cc = mm.compile_controller(s.controller, s.trajectory, build_dir=sys.argv[1], t_final=0.5)
print(repr(cc.torque(s.q0, s.z0, *s.trajectory(0.1)).tolist()))
"""


def test_concurrent_processes_building_one_key_all_succeed(tmp_path):
    import sys
    children = [subprocess.Popen([sys.executable, "-c", _BUILD_IN_CHILD, str(tmp_path)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    results = [child.communicate(timeout=300) for child in children]
    assert all(child.returncode == 0 for child in children), [err[-2000:] for _, err in results]
    assert len({out for out, _ in results}) == 1
    builds = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
    assert len(builds) == 1 and not any(p.name.startswith(".") for p in tmp_path.iterdir())


def test_committed_codegen_is_current(scenario, tmp_path):
    generated = codegen.generate(scenario.controller, scenario.trajectory, tmp_path)
    for name in generated.files:
        committed = REPO / "codegen" / name
        assert committed.read_bytes() == (tmp_path / name).read_bytes(), (
            f"codegen/{name} is stale: run `make codegen` and commit")


def test_singular_and_bad_input_through_ctypes(compiled, scenario):
    q = scenario.q0.copy()
    q[7] = 0.0  # θ3 = 0
    yd = scenario.trajectory(0.0)
    with pytest.raises(mm.SingularConfigurationError, match="arm") as info:
        compiled.torque(q, scenario.z0, *yd)
    assert info.value.condition == "arm" and info.value.threshold == scenario.controller.thresholds[1]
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
    with pytest.raises(ValueError, match="Q"):
        compiled.margins_batch(np.full((3, 8), np.inf))


def test_compiled_simulation_refuses_a_singular_start(compiled, scenario):
    for theta3 in (-0.0005, 0.0):  # lever arm √(l3 |sin θ3| ρ) = 7.1e-3 m and 0, below 0.01 m
        q = scenario.q0.copy()
        q[7] = theta3
        with pytest.raises(mm.SingularConfigurationError, match="arm") as info:
            compiled.simulate(q, scenario.z0)
        assert info.value.time == 0.0


def test_overflowing_inputs_raise_through_ctypes(compiled, scenario):
    yd = scenario.trajectory(0.0)
    with pytest.raises(mm.NonFiniteResultError):
        compiled.torque(scenario.q0, scenario.z0 + 1e200, *yd)
    with pytest.raises(mm.NonFiniteResultError, match="row 0"):
        compiled.torque_batch(scenario.q0[None], scenario.z0[None] + 1e200, *(v[None] for v in yd))


def test_api_refuses_fast_math(tmp_path):
    run = subprocess.run(["cc", "-ffast-math", "-c", f"-I{REPO / 'codegen'}", "-o", str(tmp_path / "api.o"),
                          str(REPO / "codegen" / "rtr_unicycle_api.c")], capture_output=True, text=True)
    assert run.returncode != 0 and "-ffast-math" in run.stderr


def test_generate_validates_its_horizon(scenario, tmp_path):
    for t_final, dt, name in ((1.0, 0.0, "dt"), (-0.01, -1e-3, "t_final"), (1.0, float("nan"), "dt")):
        with pytest.raises(ValueError, match=name):
            codegen.generate(scenario.controller, scenario.trajectory, tmp_path, t_final=t_final, dt=dt)


def test_c_api_status_codes(compiled):
    f, dp = compiled.library.functions, ctypes.POINTER(ctypes.c_double)
    buf = lambda n: np.zeros(n).ctypes.data_as(dp)  # noqa: E731
    thresholds = np.array([0.02, 0.01]).ctypes.data_as(dp)
    status = f["control"](None, buf(5), buf(5), buf(5), buf(5), buf(5), buf(5), thresholds, buf(5), None)
    assert status == mm.c_api.STATUS["BAD_ARGUMENT"]
    nan = np.full(8, np.nan)
    status = f["control"](nan.ctypes.data_as(dp), buf(5), buf(5), buf(5), buf(5), buf(5), buf(5), thresholds, buf(5), None)
    assert status == mm.c_api.STATUS["NONFINITE_INPUT"]
    q0 = np.array([0, 0, 0, 0, 0, np.pi / 2, 0.2, -np.pi / 2]).ctypes.data_as(dp)
    for bad in ([0.02, 0.0], [np.nan, 0.01], [0.02, -1.0]):  # every threshold must be > 0 and finite
        status = f["control"](q0, buf(5), buf(5), buf(5), buf(5), buf(5), buf(5),
                              np.array(bad).ctypes.data_as(dp), buf(5), None)
        assert status == mm.c_api.STATUS["BAD_ARGUMENT"]
    assert f["law_batch"](-1, *([None] * 7), thresholds, None, None, None) == -mm.c_api.STATUS["BAD_ARGUMENT"]
    assert f["margins_batch"](0, None, None, None, None, None) == 0
    assert f["dets_batch"](-1, None, None, None) == mm.c_api.STATUS["BAD_ARGUMENT"]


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


def test_compiled_simulation_stops_at_singularity(build_dir):
    import casadi as ca
    scenario = mm.paper_scenario()
    t = ca.SX.sym("t")
    towards_axle = mm.DesiredTrajectory(t, ca.vertcat(0.2 - 0.1 * t, 0.3, 0.2 - 0.1 * t, 0.3, 0.0))
    compiled = mm.compile_controller(scenario.controller, towards_axle, build_dir=build_dir, t_final=3.0)
    result = compiled.simulate(scenario.q0, scenario.z0)
    python = mm.simulate(scenario.robot, scenario.controller, towards_axle, 3.0, scenario.q0, scenario.z0,
                         preflight=False)
    assert result.event.condition == python.event.condition == "platform"
    assert abs(result.event.time - python.event.time) <= 2e-3
    b = scenario.robot.params.b
    assert np.all(np.isfinite(result.q)) and np.all(np.abs(result.det_Phi_m) * b / 2 >= 0.02)


@pytest.fixture(scope="module")
def c_build(tmp_path_factory):
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("make and cc are needed for the plain-C build")
    out = tmp_path_factory.mktemp("c_build")
    subprocess.run(["make", "-C", str(REPO / "c_build"), f"OUT={out}", "all"], check=True,
                   capture_output=True, text=True)
    return out


def test_plain_c_example_matches_python(c_build, scenario):
    run = subprocess.run([str(c_build / "example")], capture_output=True, text=True, check=True)
    final = np.array([float(line.split()[2]) for line in run.stdout.splitlines() if line.startswith("final_error")])
    python = scenario.run(method="rk4", dt=1e-3)
    np.testing.assert_allclose(final, python.e[-1], rtol=1e-6, atol=1e-12)
    assert (c_build / "librtr_unicycle.so").stat().st_size > 10_000


def test_plain_c_example_clean_under_sanitizers(tmp_path):
    probe = subprocess.run(["cc", "-fsanitize=address,undefined", "-x", "c", "-", "-o", str(tmp_path / "p")],
                           input="int main(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0 or subprocess.run([str(tmp_path / "p")]).returncode != 0:
        pytest.skip("compiler has no working address/undefined sanitizers")
    run = subprocess.run(["make", "-C", str(REPO / "c_build"), f"OUT={tmp_path}", "sanitize"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "final_error 5" in run.stdout and "runtime error" not in run.stderr


def test_control_hot_path_allocates_nothing(tmp_path):
    src = REPO / "codegen"
    binary = tmp_path / "no_heap"
    build = subprocess.run(["cc", "-O2", "-Wall", "-Werror", f"-I{src}", "-o", str(binary),
                            str(REPO / "tests" / "c" / "no_heap.c"), str(src / "rtr_unicycle.c"),
                            str(src / "rtr_unicycle_api.c"), "-lm",
                            "-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc"], capture_output=True, text=True)
    if build.returncode != 0 and "wrap" in build.stderr:
        pytest.skip("linker without --wrap")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=True)
    counts = dict(line.split() for line in run.stdout.splitlines())
    assert counts["allocations"] == "0"
    assert int(counts["simulate_allocations"]) >= 2  # the counter does see allocations
