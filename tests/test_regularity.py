"""Regularity sweeps, pre-flight and zero dynamics against the paper's closed forms and hand-coded truth."""
import json
import pickle
import threading
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.errors import SingularConfigurationError, UnreachableTargetError
from mm_casadi.paper import paper_robot
from mm_casadi.outputs import mazur_outputs, yamamoto_yun_outputs
from mm_casadi.regularity import (SweepResult, mirrored_trajectory,
                                  preflight, sweep_joint_space, sweep_platform_frame,
                                  zero_dynamics)
from mm_casadi.trajectories import DesiredTrajectory, paper_trajectory



def closed_forms(theta1, theta3, P):
    """The paper's det Φ_m and det Φ_r (Section 5)."""
    reach = P.l2 + P.l3 * np.cos(theta3)
    return -(2 / P.b) * (reach * np.cos(theta1) + P.a), -P.l3 * np.sin(theta3) * reach


def trajectory(*rows):
    """A DesiredTrajectory from five functions of the SX time symbol."""
    t = ca.SX.sym("t")
    return DesiredTrajectory(t, ca.vertcat(*(row(t) if callable(row) else row for row in rows)))


def brackets(axis, values):
    """Midpoints of the intervals of ``axis`` over which ``values`` changes sign."""
    k = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    return axis[k], axis[k + 1]


@pytest.fixture(scope="module")
def mazur(robot):
    return mazur_outputs(robot)


@pytest.fixture(scope="module")
def long_arm():
    """l3 > l2, so that the singular set l2 + l3 cos θ3 = 0 (θ3 = ±2π/3) is not empty."""
    return mazur_outputs(paper_robot(l2=0.15, l3=0.3))


# --- joint-space sweep ---------------------------------------------------------------

@pytest.mark.parametrize("which", ["paper", "long_arm"])
def test_joint_grid_equals_closed_forms(which, mazur, long_arm):
    out = {"paper": mazur, "long_arm": long_arm}[which]
    t1, t3 = np.linspace(-np.pi, np.pi, 41), np.linspace(-np.pi, np.pi, 37)
    res = sweep_joint_space(out, {"theta1": t1, "theta3": t3}, fixed={"theta2": 0.07}, chunk_size=300)
    T1, T3 = np.meshgrid(t1, t3, indexing="ij")
    want_m, want_r = closed_forms(T1, T3, out.robot.params)
    assert res.shape == (41, 37) and list(res.axes) == ["theta1", "theta3"]
    np.testing.assert_allclose(res.det_Phi_m, want_m, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.det_Phi_r, want_r, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(res.joints[..., 1], 0.07)
    assert res.reachable.all()
    P = out.robot.params  # the policy's physical margins: distance from the axle, lever arm
    regular = (np.abs(want_m) * P.b / 2 >= res.thresholds["platform"]) & (
        np.sqrt(np.abs(want_r)) >= res.thresholds["arm"])
    assert res.fraction_regular == pytest.approx(regular.mean(), abs=1e-12)


def test_joint_grid_locates_the_papers_singular_sets(long_arm):
    """det Φ_r changes sign exactly at θ3 = kπ and l2 + l3 cos θ3 = 0; det Φ_m where
    (l2 + l3 cos θ3) cos θ1 + a = 0; σ_min(Φ) vanishes on them."""
    P = long_arm.robot.params
    t3 = np.linspace(-3.0, 3.0, 1200)  # ±π and 0 excluded: no grid point is exactly singular
    t1 = np.array([0.0, 1.0])
    res = sweep_joint_space(long_arm, {"theta1": t1, "theta3": t3})
    lo, hi = brackets(t3, res.det_Phi_r[0])
    roots = np.array([-np.arccos(-P.l2 / P.l3), 0.0, np.arccos(-P.l2 / P.l3)])  # ±2π/3 and 0
    assert len(lo) == len(roots) and np.all((lo < roots) & (roots < hi))
    # det Φ_m along θ1 at fixed θ3 = 0: roots where cos θ1 = −a / (l2 + l3)
    t1 = np.linspace(-3.1, 3.1, 1001)
    res = sweep_joint_space(long_arm, {"theta1": t1, "theta3": [0.0]})
    lo, hi = brackets(t1, res.det_Phi_m[:, 0])
    root = np.arccos(-P.a / (P.l2 + P.l3))
    assert len(lo) == 2 and np.all((lo < [-root, root]) & ([-root, root] < hi))
    # exactly on the sets: determinants and σ_min vanish
    on = sweep_joint_space(long_arm, {"theta1": [0.3], "theta3": [0.0, np.pi, 2 * np.pi / 3]})
    np.testing.assert_allclose(on.det_Phi_r[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(on.sigma_min[0], 0.0, atol=1e-14)
    assert not on.regular.any() and on.fraction_regular == 0.0


def test_sigma_min_does_not_depend_on_platform_pose_or_theta2(mazur, rng):
    """Φ(q) = diag(R(θ), I) Φ(q with x = y = θ = 0): the sweeps may set the pose to zero."""
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 8)
        q0 = q.copy()
        q0[:5], q0[6] = 0.0, 0.0
        Phi, Phi0 = (np.array(mazur.functions["Phi"](x)) for x in (q, q0))
        c, s = np.cos(q[2]), np.sin(q[2])
        rotation = np.eye(5)
        rotation[:2, :2] = [[c, -s], [s, c]]
        np.testing.assert_allclose(Phi, rotation @ Phi0, atol=1e-14)
        np.testing.assert_allclose(np.linalg.svd(Phi, compute_uv=False),
                                   np.linalg.svd(Phi0, compute_uv=False), rtol=1e-12)
    res = sweep_joint_space(mazur, {"theta1": [0.4, -2.0], "theta3": [-1.0, 0.5, 2.5]})
    q = np.zeros(8)
    q[[5, 7]] = -2.0, 0.5
    q[:3] = 1.0, -2.0, 0.7  # any pose
    assert res.sigma_min[1, 1] == pytest.approx(
        np.linalg.svd(np.array(mazur.functions["Phi"](q)), compute_uv=False)[-1], rel=1e-12)


# --- platform-frame sweep ------------------------------------------------------------

def test_platform_grid_front_and_back_halves(mazur):
    P = mazur.robot.params
    xs, ys, zs = np.linspace(-0.45, 0.85, 53), np.linspace(-0.6, 0.6, 49), np.array([-0.1, 0.2])
    res = sweep_platform_frame(mazur, xs, ys, zs, chunk_size=500)
    assert res.shape == (2, 53, 49, 2) and list(res.axes) == ["branch", "x_p", "y_p", "z_p"]
    X, Y, _ = np.meshgrid(xs, ys, zs, indexing="ij")
    rho = np.hypot(X - P.a, Y)
    reachable = np.abs(rho - P.l2) <= P.l3 * (1 + 1e-12)  # boundary points count as reachable
    for b, branch in enumerate((-1, 1)):
        np.testing.assert_array_equal(res.reachable[b], reachable)
        ok = reachable
        assert np.all(np.isnan(res.det_Phi_m[b][~ok])) and np.all(np.isnan(res.sigma_min[b][~ok]))
        # det Φ_m = −(2/b) x_p: the wheel axis x_p = 0 splits front from back
        np.testing.assert_allclose(res.det_Phi_m[b][ok], -(2 / P.b) * X[ok], atol=1e-13)
        off_axis = ok & (np.abs(X) > 1e-9)
        np.testing.assert_array_equal(np.sign(res.det_Phi_m[b][off_axis]), -np.sign(X[off_axis]))
        # det Φ_r = −l3 sin θ3 · ρ with sin θ3 = branch · √(1 − ((ρ − l2)/l3)²)
        sin3 = branch * np.sqrt(np.clip(P.l3**2 - (rho - P.l2) ** 2, 0, None)) / P.l3
        # atol: on the reach boundary sin θ3 = √(1 − cos² θ3) is ill-conditioned (√ of a
        # cancellation), ~1e-8 absolute whichever way it is computed
        np.testing.assert_allclose(res.det_Phi_r[b][ok], -P.l3 * sin3[ok] * rho[ok], atol=1e-8)
        theta3 = res.joints[b, ..., 2][ok]
        assert np.all(branch * theta3 >= 0)
    assert (np.sign(res.det_Phi_m[0][reachable & (X > 1e-9)]) < 0).all()  # the front half
    assert 0.0 < res.fraction_regular < 1.0


def test_yamamoto_yun_side_by_side(robot, mazur):
    P = robot.params
    yy = yamamoto_yun_outputs(robot, [np.pi / 2, P.l3, -np.pi / 2])  # the point (a, l2)
    angles = np.linspace(-np.pi, np.pi, 31)
    ours, theirs = sweep_joint_space(mazur, {"theta1": angles, "theta3": angles}), sweep_joint_space(yy, {"theta1": angles, "theta3": angles})
    np.testing.assert_allclose(theirs.det_Phi_m, -2 * P.a / P.b, rtol=1e-12)  # constant
    np.testing.assert_allclose(theirs.det_Phi_r, 1.0)
    assert theirs.fraction_regular == 1.0 > ours.fraction_regular
    plane = sweep_platform_frame(yy, np.linspace(-0.4, 0.8, 21), np.linspace(-0.5, 0.5, 21))
    np.testing.assert_allclose(plane.det_Phi_m[plane.reachable], -2 * P.a / P.b, rtol=1e-12)
    on_axle = yamamoto_yun_outputs(robot, q_r_ref=[np.pi, 0.0, np.arccos((P.a - P.l2) / P.l3)])
    axle = sweep_joint_space(on_axle, {"theta1": angles[::3], "theta3": angles[::3]})
    np.testing.assert_allclose(axle.det_Phi_m, 0.0, atol=1e-12)
    assert axle.fraction_regular == 0.0


# --- files, executors, checkpoints ---------------------------------------------------

def assert_same_sweep(a: SweepResult, b: SweepResult):
    assert list(a.axes) == list(b.axes)
    for name in a.axes:
        np.testing.assert_array_equal(a.axes[name], b.axes[name])
    for name in ("joints", "reachable", "det_Phi_m", "det_Phi_r", "sigma_min"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.thresholds, a.outputs, a.model) == (b.thresholds, b.outputs, b.model)
    for name in a.margins:
        np.testing.assert_array_equal(a.margins[name], b.margins[name])


def test_save_load_round_trip(mazur, tmp_path):
    joint = sweep_joint_space(mazur, {"theta1": np.linspace(-3, 3, 7), "theta3": np.linspace(-3, 3, 5)},
                              policy=mm.RegularityPolicy(platform=0.03, arm=0.02))
    plane = sweep_platform_frame(mazur, np.linspace(-0.4, 0.8, 6), np.linspace(-0.5, 0.5, 4))
    for res, name in ((joint, "joint.npz"), (plane, "plane.npz")):
        res.save(tmp_path / name)
        back = SweepResult.load(tmp_path / name)
        assert_same_sweep(res, back)
        assert back.fraction_regular == res.fraction_regular
    with np.load(tmp_path / "joint.npz") as data:
        assert data["det_Phi_m"].shape == data["det_Phi_r"].shape == (7, 5)
        assert data["theta1"].shape == (7,) and data["theta3"].shape == (5,)
    both = tmp_path / "both.npz"
    np.savez(both, **joint.to_arrays(), **plane.to_arrays("platform_"))
    assert_same_sweep(SweepResult.load(both), joint)
    assert_same_sweep(SweepResult.load(both, prefix="platform_"), plane)


class PicklingExecutor(Executor):
    """Runs each task in this thread after a pickle round trip, as a remote worker would."""

    def submit(self, fn, *args, **kwargs):
        fn, args, kwargs = pickle.loads(pickle.dumps((fn, args, kwargs)))
        future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


@pytest.mark.parametrize("executor", [None, "threads", "pickling"])
def test_chunked_executors_equal_one_serial_call(mazur, executor):
    t1, t3 = np.linspace(-np.pi, np.pi, 23), np.linspace(-np.pi, np.pi, 19)
    ex = {"threads": ThreadPoolExecutor(2), "pickling": PicklingExecutor()}.get(executor)
    res = sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, executor=ex, chunk_size=37)  # 437 = 11·37 + 30
    T1, T3 = np.meshgrid(t1, t3, indexing="ij")
    Q = np.zeros((T1.size, 8))
    Q[:, 5], Q[:, 7] = T1.ravel(), T3.ravel()
    serial = mazur.margins(Q)
    for name in ("det_Phi_m", "det_Phi_r", "sigma_min"):
        np.testing.assert_allclose(getattr(res, name).ravel(), serial[name], rtol=1e-14, atol=1e-15)
    if ex is not None:
        ex.shutdown()


def test_dask_local_cluster_equals_threads(mazur):
    distributed = pytest.importorskip("distributed")
    t1, t3 = np.linspace(-3, 3, 15), np.linspace(-3, 3, 11)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, executor=client.get_executor(), chunk_size=40)
    assert_same_sweep(res, sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, chunk_size=40))


class CountingMargins:
    """``outputs.margins`` that counts its calls and fails after ``fail_after`` of them."""

    def __init__(self, outputs, fail_after=None):
        self.outputs, self.fail_after, self.calls, self.lock = outputs, fail_after, 0, threading.Lock()

    def __call__(self, Q):
        with self.lock:
            self.calls += 1
            if self.fail_after is not None and self.calls > self.fail_after:
                raise RuntimeError("interrupted")
        return self.outputs.margins(Q)


def test_checkpoint_resumes_an_interrupted_sweep(mazur, tmp_path):
    t1, t3 = np.linspace(-np.pi, np.pi, 30), np.linspace(-np.pi, np.pi, 20)
    n_chunks = 600 // 50
    reference = sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, chunk_size=50)
    broken = CountingMargins(mazur, fail_after=5)
    with ThreadPoolExecutor(2) as pool, pytest.raises(RuntimeError, match="interrupted"):
        sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, chunk_size=50, checkpoint=tmp_path, margins=broken,
                          executor=pool)
    (store,) = tmp_path.iterdir()
    stored = sorted(store.glob("chunk_*.npz"))
    assert len(stored) == 5  # every chunk that finished is on disk, nothing else
    assert json.loads((store / "sweep.json").read_text())["points"] == 600
    resumed = CountingMargins(mazur)
    res = sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, chunk_size=50, checkpoint=tmp_path, margins=resumed)
    assert resumed.calls == n_chunks - 5  # finished chunks were not recomputed
    assert_same_sweep(res, reference)
    again = CountingMargins(mazur)
    assert_same_sweep(sweep_joint_space(mazur, {"theta1": t1, "theta3": t3}, chunk_size=50, checkpoint=tmp_path,
                                        margins=again), reference)
    assert again.calls == 0
    other = CountingMargins(mazur)  # another grid is another sweep: nothing is reused
    sweep_joint_space(mazur, {"theta1": t1, "theta3": t3 + 0.1}, chunk_size=50, checkpoint=tmp_path, margins=other)
    assert other.calls == n_chunks and len(list(tmp_path.iterdir())) == 2


def test_progress_bar_on_stderr(mazur, capsys):
    sweep_joint_space(mazur, {"theta1": np.linspace(-3, 3, 10), "theta3": np.linspace(-3, 3, 10)}, chunk_size=30,
                      progress=True)
    err = capsys.readouterr().err
    assert "0/4" in err and "4/4" in err and err.endswith("\n")


def test_bad_arguments_are_refused(mazur):
    with pytest.raises(ValueError, match="theta1"):
        sweep_joint_space(mazur, {"theta1": [], "theta3": [0.0]})
    with pytest.raises(ValueError, match="unknown joint"):
        sweep_joint_space(mazur, {"theta9": [0.0]})
    with pytest.raises(ValueError, match="x_p"):
        sweep_platform_frame(mazur, [np.nan], [0.0])
    with pytest.raises(ValueError, match="chunk_size"):
        sweep_joint_space(mazur, {"theta1": [0.0], "theta3": [0.5]}, chunk_size=0)
    with pytest.raises(ValueError, match="platform"):
        sweep_joint_space(mazur, {"theta1": [0.0], "theta3": [0.5]}, policy=mm.RegularityPolicy(platform=-1.0))
    with pytest.raises(ValueError, match="sigma_min"):
        sweep_joint_space(mazur, {"theta1": [0.0, 1.0], "theta3": [0.5]}, margins=lambda Q: dict(
            mazur.margins(Q), sigma_min=np.zeros(1)))


# --- pre-flight ----------------------------------------------------------------------

def test_preflight_of_the_papers_trajectory(mazur, rng):
    P = mazur.robot.params
    report = preflight(mazur, paper_trajectory(), 10.0, dt=0.01, raise_on_singular=True)
    assert report.regular and report.violation is None and report.reachable.all()
    t = np.linspace(0.0, 10.0, 1001)
    np.testing.assert_allclose(report.t, t, atol=1e-12)
    x_p, y_p = 0.5, -0.3 * np.cos(2 * t)  # y_d(t) = (2t, 0, 0.5, −0.3 cos 2t, 0)
    rho = np.hypot(x_p - P.a, y_p)
    det_m = np.full_like(t, -(2 / P.b) * x_p)
    det_r = P.l3 * rho * np.sqrt(P.l3**2 - (rho - P.l2) ** 2) / P.l3  # branch −1: sin θ3 < 0
    minima = report.minima
    assert minima["det_Phi_m"][0] == pytest.approx(np.abs(det_m).min(), rel=1e-12)
    assert minima["det_Phi_r"][0] == pytest.approx(det_r.min(), rel=1e-12)
    assert minima["det_Phi_r"][0] == pytest.approx(P.l3 * P.l2, rel=1e-5)  # near y_p = 0
    i = np.searchsorted(t, minima["det_Phi_r"][1])
    assert np.cos(2 * t[i]) == pytest.approx(0.0, abs=0.02)
    np.testing.assert_allclose(report.det_Phi_m, det_m, rtol=1e-12)
    np.testing.assert_allclose(report.det_Phi_r, det_r, rtol=1e-10)
    # σ_min along the solution, at any heading, from Φ's singular values
    for k in rng.integers(0, t.size, 5):
        q = np.r_[rng.normal(size=3), 0.0, 0.0, report.joints[k]]
        assert report.sigma_min[k] == pytest.approx(np.linalg.svd(
            np.array(mazur.functions["Phi"](q)), compute_uv=False)[-1], rel=1e-12)
    assert minima["sigma_min"][0] == pytest.approx(report.sigma_min.min())


def test_preflight_refuses_a_trajectory_through_the_wheel_axis(mazur):
    crossing = trajectory(lambda t: 2 * t, 0, lambda t: 0.3 - 0.1 * t, 0.3, 0)  # x_p = 0 at t = 3
    coarse = mm.RegularityPolicy(platform=1e-3)  # so that the samples step over the band
    with pytest.raises(SingularConfigurationError, match="platform") as info:
        preflight(mazur, crossing, 5.0, dt=0.07, policy=coarse, raise_on_singular=True)
    assert info.value.condition == "platform"
    assert info.value.time == pytest.approx(3.0, abs=1e-9)  # a sign change between samples
    report = preflight(mazur, crossing, 5.0, dt=0.01)  # reported, not raised
    assert not report.regular and report.violation.condition == "platform"
    assert abs(report.violation.time - 2.8) <= 0.011  # 0.02 m from the axle: x_p = 0.3 − 0.1 t
    text = repr(report)  # concise: the verdict and the lowest margins, not 501 samples of each array
    assert len(text) < 300 and "501 samples on [0, 5] s" in text and "first violation: platform at t = 2.8" in text
    assert "min |margin|: platform 5.55e-17 m at 3 s" in text  # x_p = 0.3 − 0.1 t reaches the axle at t = 3 s


def test_preflight_names_arm_singularity_and_loss_of_reach(mazur):
    P = mazur.robot.params
    # the reach ρ touches l2 + l3 (θ3 → 0) at t = 1 without leaving it
    c3 = lambda t: 1 - 1e-8 - 0.5 * (t - 1) ** 2  # noqa: E731
    touching = trajectory(lambda t: t, 0, lambda t: P.a + P.l2 + P.l3 * c3(t), 0, 0)
    with pytest.raises(SingularConfigurationError) as info:
        preflight(mazur, touching, 2.0, raise_on_singular=True)
    assert info.value.condition == "arm" and abs(info.value.time - 1.0) < 0.1
    # ρ = 0.3005 + 0.1 t leaves l2 + l3 = 0.5 at t = 1.995, between samples (no sample lands
    # on the singular reach boundary, which would be reported first as det_Phi_r)
    leaving = trajectory(lambda t: t, 0, lambda t: 0.5005 + 0.1 * t, 0, 0)
    with pytest.raises(UnreachableTargetError, match="reach") as info:
        preflight(mazur, leaving, 3.0, raise_on_singular=True)
    assert isinstance(info.value, ValueError) and info.value.condition == "unreachable"
    assert info.value.time == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(info.value.point, [0.7005, 0.0, 0.0], atol=1e-12)
    report = preflight(mazur, leaving, 3.0)
    assert np.isnan(report.det_Phi_m[~report.reachable]).all()
    assert report.minima["det_Phi_r"][1] < 2.0
    with pytest.raises(ValueError, match="outputs"):
        preflight(mazur, trajectory(lambda t: t, 0, 0.5, 0), 1.0)


@pytest.mark.slow
def test_a_raising_preflight_solves_nothing_beyond_the_first_unreachable_sample(mazur, monkeypatch):
    """Warm-started from the start's joints (the tracked route), a check that raises stops at the
    first unreachable sample: the same error as the whole report's, and no target beyond it
    solved (each unreachable sample costs a whole damped-Newton solve: the naive start of the
    optimisation demo paper_a_minus waited 27 s for its error at t = 0)."""
    from mm_casadi.regularity import ik

    leaving = trajectory(lambda t: t, 0, lambda t: 0.5005 + 0.1 * t, 0, 0)  # out of reach at t = 2 s
    q_r0 = mazur.robot.arm.inverse_kinematics([0.5005, 0.0, 0.0])[0].ravel()
    solved = []
    solve = ik._solve

    def recording(f, q, yd, *args, **kwargs):
        solved.append(np.asarray(yd)[:, 0].max())  # the farthest x_p asked for
        return solve(f, q, yd, *args, **kwargs)
    monkeypatch.setattr(ik, "_solve", recording)
    whole = preflight(mazur, leaving, 4.0, dt=0.05, q_r0=q_r0)
    assert not whole.reachable.all() and max(solved) == pytest.approx(0.9005)
    with pytest.raises(UnreachableTargetError) as expected:
        whole.raise_if_singular()
    solved.clear()
    with pytest.raises(UnreachableTargetError) as info:
        preflight(mazur, leaving, 4.0, dt=0.05, q_r0=q_r0, raise_on_singular=True)
    assert str(info.value) == str(expected.value) and info.value.time == pytest.approx(2.0, abs=1e-9)
    assert max(solved) == pytest.approx(0.7005, abs=1e-12)  # the first unreachable target, no farther


# --- zero dynamics -------------------------------------------------------------------

def rk4_heading(rate, theta0, t):
    """Hand-coded RK4 of θ̇ = rate(t, θ) on the grid t (4 substeps per interval)."""
    theta = [theta0]
    for t0, t1 in zip(t[:-1], t[1:]):
        x, h = theta[-1], (t1 - t0) / 4
        for j in range(4):
            s = t0 + j * h
            k1 = rate(s, x)
            k2 = rate(s + h / 2, x + h / 2 * k1)
            k3 = rate(s + h / 2, x + h / 2 * k2)
            k4 = rate(s + h, x + h * k3)
            x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        theta.append(x)
    return np.array(theta)


def paper_outputs(sign):
    """The paper's outputs on its robot (front half), or on the mirrored robot a = −0.2 (back half)."""
    return mazur_outputs(paper_robot(a=0.2 * sign))


@pytest.mark.parametrize("sign", [1, -1])  # front half (paper), mirrored into the back half
def test_zero_dynamics_match_hand_coded_heading(sign):
    """The general zero dynamics (the whole q integrated on y(q) = y_d) give the unicycle's
    closed formula θ̇ = (−sin θ Ẋ_d + cos θ Ẏ_d − ẏ_pd)/x_pd."""
    desired = paper_trajectory() if sign == 1 else mirrored_trajectory(paper_trajectory())
    zd = zero_dynamics(paper_outputs(sign), desired, 3.0, theta0=0.1, dt=0.01)
    # Ẋ_d = 2, Ẏ_d = 0, ẏ_pd = 0.6 sin 2t, x_pd = ±0.5
    want = rk4_heading(lambda t, th: (-2 * np.sin(th) - 0.6 * np.sin(2 * t)) / (sign * 0.5), 0.1, zd.t)
    np.testing.assert_allclose(zd.theta, want, atol=2e-9)  # measured 2.6e-10
    np.testing.assert_allclose(zd.dtheta_dot_dtheta, -sign * 4 * np.cos(zd.theta), atol=2e-7)  # 3.4e-8
    y = np.asarray(zd.q.shape[0] and paper_outputs(sign).functions["y"].map(zd.t.size)(zd.q.T)).T
    np.testing.assert_allclose(y, desired(zd.t)[0], atol=1e-8)  # on the output manifold throughout


def test_front_half_heading_is_stable_mirrored_is_not():
    front = paper_trajectory()
    back = mirrored_trajectory(front)
    eps = 1e-6

    def growth(desired, until):
        """Δθ(t)/Δθ(0) of neighbouring headings, and its linear prediction exp ∫ ∂θ̇/∂θ dt."""
        outputs = paper_outputs(1 if desired is front else -1)
        a, b = zero_dynamics(outputs, desired, 10.0), zero_dynamics(outputs, desired, 10.0, theta0=eps)
        i = np.searchsorted(a.t, until)
        J = a.dtheta_dot_dtheta[: i + 1]
        predicted = np.exp(np.sum((J[1:] + J[:-1]) / 2 * np.diff(a.t[: i + 1])))
        return a, (b.theta[i] - a.theta[i]) / eps, predicted

    a, ratio, predicted = growth(front, 0.5)
    assert np.abs(a.theta).max() < 0.35 and a.dtheta_dot_dtheta.mean() < -3.0  # bounded, stable
    assert ratio < 0.2 and ratio == pytest.approx(predicted, rel=1e-2)  # neighbours converge
    c, ratio, predicted = growth(back, 0.6)
    assert np.all(c.dtheta_dot_dtheta[c.t <= 0.6] > 0)  # positive linearisation about θ ≈ 0
    assert ratio > 5 and ratio == pytest.approx(predicted, rel=1e-2)  # neighbours diverge
    assert np.abs(c.theta).max() > 2.0  # the heading leaves θ ≈ 0: the platform turns round
    # the mirrored task is regular for the mirrored robot: regularity does not imply stability
    mirrored_robot = mazur_outputs(paper_robot(a=-0.2))
    report = preflight(mirrored_robot, back, 10.0, raise_on_singular=True)
    np.testing.assert_allclose(report.det_Phi_m, 2 / mirrored_robot.robot.params.b * 0.5)
    twice = mirrored_trajectory(back)
    t = np.linspace(0, 3, 7)
    np.testing.assert_allclose(twice(t)[0], front(t)[0], atol=0)


def test_zero_dynamics_refuse_the_wheel_axis():
    crossing = trajectory(lambda t: 2 * t, 0, lambda t: 0.3 - 0.1 * t, 0.3, 0)
    with pytest.raises(SingularConfigurationError, match="wheel axle"):
        zero_dynamics(mazur_outputs(paper_robot()), crossing, 5.0)


def test_empty_batches_and_bad_heading_are_handled(mazur):
    empty = mazur.margins(np.zeros((0, 8)))
    assert all(v.shape == (0,) for v in empty.values())
    with pytest.raises(ValueError, match="theta0"):
        zero_dynamics(mazur, paper_trajectory(), 1.0, theta0=float("nan"))
