"""The fast compiled paths: the exported right-hand side, DOP853 in C, the METH_FASTCALL extension, batches of four."""
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.simulate import closed_loop
from conftest import random_state
from test_codegen import regular_batch


@pytest.fixture(scope="module")
def scenario(paper):
    return paper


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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


# ------------------------------------------------------------------ the METH_FASTCALL extension

def test_the_extension_computes_the_casadi_law(compiled, scenario, rng):
    assert compiled.uses_extension, mm.fastcall_unavailable(compiled.library.path)
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 1500)
    assert Q.shape[0] >= 1000
    want = np.asarray(scenario.controller.law.map(Q.shape[0])(Q.T, Z.T, YD.T, YD_DOT.T, YD_DDOT.T)).T
    got = np.array([compiled.torque(*(a[i] for a in (Q, Z, YD, YD_DOT, YD_DDOT))) for i in range(Q.shape[0])])
    assert np.abs(got - want).max() / np.abs(want).max() < 1e-10  # measured ~1e-15
    out = np.empty(5)
    assert compiled.torque(Q[0], Z[0], YD[0], YD_DOT[0], YD_DDOT[0], out=out) is out
    np.testing.assert_array_equal(out, got[0])
    # other arguments take the ctypes path (lists, big-endian, strided views) and give the same u
    strided = np.repeat(Q[:1], 2, axis=0).T.copy().T[0]  # a column view of a Fortran array: not contiguous
    for args in ((list(Q[0]), Z[0], YD[0], YD_DOT[0], YD_DDOT[0]), (Q[0].astype(">f8"),) +
                 tuple(a[0] for a in (Z, YD, YD_DOT, YD_DDOT)), (strided, Z[0], YD[0], YD_DOT[0], YD_DDOT[0])):
        np.testing.assert_allclose(compiled.torque(*args), got[0], rtol=1e-12)
    fresh = compiled.with_parameters(Kp=4.0)
    slow = mm.CompiledController(None, None, compiled.library, fresh.p, extension=False)
    assert fresh.uses_extension and not slow.uses_extension
    np.testing.assert_array_equal(fresh.torque(Q[1], Z[1], YD[1], YD_DOT[1], YD_DDOT[1]),
                                  slow.torque(Q[1], Z[1], YD[1], YD_DOT[1], YD_DDOT[1]))


def test_the_extension_refuses_what_the_ctypes_path_refuses(compiled, scenario):
    yd = [np.ascontiguousarray(a) for a in scenario.trajectory(0.3)]
    singular = scenario.q0.copy()
    singular[7] = 0.0
    with pytest.raises(mm.SingularConfigurationError, match="arm"):
        compiled.torque(singular, scenario.z0, *yd)
    with pytest.raises(ValueError, match="q"):
        compiled.torque(np.full(8, np.nan), scenario.z0, *yd)
    with pytest.raises(ValueError, match="q"):
        compiled.torque(scenario.q0[:7], scenario.z0, *yd)
    for out in (np.empty(5, np.float32), np.empty(4), np.empty(5)[::-1].copy()[:4]):
        with pytest.raises(ValueError, match="out"):
            compiled.torque(scenario.q0, scenario.z0, *yd, out=out)
    frozen = np.empty(5)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="out"):
        compiled.torque(scenario.q0, scenario.z0, *yd, out=frozen)


def test_closing_a_controller_unloads_its_library_despite_the_extension(compiled, scenario, tmp_path):
    import shutil
    copy = tmp_path / "copy"
    shutil.copytree(compiled.library.path, copy)  # another file: its own dlopen handle
    cc = mm.CompiledController.from_build(copy)
    yd = [np.ascontiguousarray(a) for a in scenario.trajectory(0.3)]
    assert cc.uses_extension
    np.testing.assert_array_equal(cc.torque(scenario.q0, scenario.z0, *yd),
                                  compiled.torque(scenario.q0, scenario.z0, *yd))
    mapped = lambda: str(copy) in open("/proc/self/maps").read()  # noqa: E731
    assert mapped()
    cc.close()
    assert not mapped()
    with pytest.raises(mm.LibraryError, match="closed"):
        cc.torque(scenario.q0, scenario.z0, *yd)


def test_without_python_headers_the_controller_uses_ctypes(compiled, scenario, monkeypatch, tmp_path):
    import sysconfig
    paths = dict(sysconfig.get_paths(), include=str(tmp_path / "no_headers"))
    monkeypatch.setattr(sysconfig, "get_paths", lambda *a, **k: paths)
    assert "no Python headers" in mm.fastcall_unavailable(tmp_path)
    cc = mm.CompiledController(scenario.controller, scenario.trajectory, compiled.library)
    assert not cc.uses_extension
    yd = [np.ascontiguousarray(a) for a in scenario.trajectory(0.3)]
    np.testing.assert_allclose(cc.torque(scenario.q0, scenario.z0, *yd),
                               np.asarray(scenario.controller.law(scenario.q0, scenario.z0, *yd)).ravel(), rtol=1e-12)


# ------------------------------------------------------------------ four states per call (AVX2 + libmvec)

def test_batches_of_four_give_the_single_call_results_row_by_row(compiled, scenario, rng):
    Q, Z, YD, YD_DOT, YD_DDOT = regular_batch(rng, scenario.controller, 40)
    Q, Z, YD, YD_DOT, YD_DDOT = (np.ascontiguousarray(a[:11]) for a in (Q, Z, YD, YD_DOT, YD_DDOT))
    Q[1, 3], Q[5, 7] = np.nan, 0.0  # a NaN and a singular arm inside the first two groups of four
    P = np.tile(compiled.p, (11, 1))
    P[6, compiled.parameters.kp.start] = -1.0  # a bad gain in the second group
    f = compiled.library.functions["law_batch"]
    ptr = mm.compiled._ptr
    U, M, status = np.empty((11, 5)), np.empty((11, compiled.ncond)), np.empty(11, dtype=np.intc)
    failed = f(11, *(ptr(a) for a in (Q, Z, YD, YD_DOT, YD_DDOT, P)), P.shape[1], ptr(U), ptr(M),
               status.ctypes.data_as(mm.c_api._ip))
    single = mm.CompiledController(None, None, compiled.library, compiled.p, extension=False)
    code = mm.c_api.STATUS
    assert failed == 3
    assert list(status[[1, 5, 6]]) == [code["NONFINITE_INPUT"], code["SINGULAR_PHI_R"], code["BAD_PARAMETER"]]
    assert np.isnan(U[[1, 5, 6]]).all()
    for i in set(range(11)) - {1, 5, 6}:
        assert status[i] == 0
        u = single.torque(Q[i], Z[i], YD[i], YD_DOT[i], YD_DDOT[i])
        assert np.abs(U[i] - u).max() <= 1e-12 * np.abs(u).max()  # libmvec's sin/cos within a few ulp
    want = np.asarray(scenario.controller.law.map(11)(Q.T, Z.T, YD.T, YD_DOT.T, YD_DDOT.T)).T
    ok = status == 0
    assert np.abs(U[ok] - want[ok]).max() / np.abs(want[ok]).max() < 1e-10


def test_determinant_batches_of_four_against_the_closed_forms(compiled, scenario, rng):
    p = scenario.robot.params
    Q = rng.uniform(-np.pi, np.pi, (1003, 8))
    Q[:, 6] = rng.uniform(0, 0.5, 1003)
    d = compiled.margins_batch(Q, sigma_min=False)
    reach = p.l2 + p.l3 * np.cos(Q[:, 7])
    assert np.abs(d["det_Phi_m"] + (2 / p.b) * (reach * np.cos(Q[:, 5]) + p.a)).max() < 1e-13  # measured 4e-15
    assert np.abs(d["det_Phi_r"] + p.l3 * np.sin(Q[:, 7]) * reach).max() < 1e-14
    Q[9, 2] = np.inf  # inside the third group of four: the row is named
    with pytest.raises(ValueError, match="row 9"):
        compiled.margins_batch(Q, sigma_min=False)


def test_the_vector_translation_refuses_what_it_does_not_know(scenario, tmp_path):
    generated = mm.codegen.generate(scenario.controller, scenario.trajectory, tmp_path)
    source = (tmp_path / "rtr_unicycle.c").read_text()
    law = mm.simd.vector_function(source, "rtr_unicycle_law", "v_law")
    assert law.count("MM_LOAD(") == source.split("casadi_f0(const")[1].split("\n}\n")[0].count(" : 0;")
    assert "cos(" not in law.replace("mm_v4_cos(", "")  # every libm call is a vector helper
    assert "mm_v4_vcos(" in mm.simd.vector_function(source, "rtr_unicycle_law", "v", libmvec=True)
    fake = ("CASADI_SYMBOL_EXPORT int f(const casadi_real** arg, casadi_real** res) {\n  return casadi_f9(arg);\n}\n"
            "static int casadi_f9(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
            "  casadi_real a0;\n  a0=atan2(a0,a0);\n  return 0;\n}\n")
    assert mm.simd.vector_function(fake, "f", "v") is None  # atan2: not translated, the batch stays scalar
    assert mm.simd.vector_function(source, "no_such_function", "v") is None
    section = mm.simd.simd_section(fake, {"law": ("f", False)})
    assert "#define SIMD_LAW 0" in section and "static void simd_law" not in section
    assert generated.name == "rtr_unicycle"


def test_condition_batches_of_four_agree_with_the_single_rows(compiled, scenario, rng):
    Q, Z = random_state(rng, scenario.robot, 11)
    X = np.ascontiguousarray(np.c_[Q, Z])
    M = compiled.conditions_batch(X)
    for i in range(11):  # one row: the scalar code with libm; four: libmvec's sin/cos (a few ulp)
        np.testing.assert_allclose(M[i], compiled.conditions_batch(X[i:i + 1])[0], rtol=4e-15, atol=1e-15)
    want = scenario.controller.outputs.functions["conditions"].map(11)(Q.T, Z.T)
    assert np.abs(M - np.asarray(want).T).max() < 1e-12
    at_rest = compiled.margins_batch(Q, sigma_min=False)
    np.testing.assert_array_equal(np.c_[at_rest["platform"], at_rest["arm"]],
                                  compiled.conditions_batch(np.c_[Q, np.zeros((11, 5))]))
    X[6, 9] = np.nan
    with pytest.raises(ValueError, match="row 6"):
        compiled.conditions_batch(X)


_IMPORT_EXTENSION_IN_CHILD = """
import sys, time
from mm_casadi import fastcall
time.sleep(float(sys.argv[2]))  # staggered starts: one child writes while another compiles
module = fastcall.fastcall_module(sys.argv[1])
assert module is not None, fastcall.fastcall_unavailable(sys.argv[1])
print(module.Law.__name__)
"""


@pytest.mark.slow
def test_concurrent_builds_of_the_extension_all_import_it(tmp_path):
    # under load (more builders than cores, starts spread over a compile's duration), every
    # child imports a complete module: the extension is built in a private directory and renamed
    if mm.fastcall_unavailable(tmp_path / "probe"):
        pytest.skip(mm.fastcall_unavailable(tmp_path / "probe"))
    for round_ in range(2):
        root = tmp_path / f"round{round_}"
        children = [subprocess.Popen([sys.executable, "-c", _IMPORT_EXTENSION_IN_CHILD, str(root), f"{0.05 * k:.2f}"],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(8)]
        results = [child.communicate(timeout=300) for child in children]
        assert all(child.returncode == 0 for child in children), [err[-1500:] for _, err in results]
        (directory,) = [p for p in root.iterdir()]
        assert not [p.name for p in directory.iterdir() if p.name.startswith(".")]  # no staging left
