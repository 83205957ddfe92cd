"""Outputs: Φ, Φ̇ z and the paper's closed-form determinants, for any parameters."""
import numpy as np
import pytest

import mm_casadi as mm
from conftest import random_state


def num(x):
    return np.array(x, dtype=float)


def paper_dets(q, P):
    t1, t3 = q[5], q[7]
    reach = P.l2 + P.l3 * np.cos(t3)
    return -(2 / P.b) * (reach * np.cos(t1) + P.a), -P.l3 * np.sin(t3) * reach


@pytest.mark.parametrize("seed", range(5))
def test_determinants_equal_paper_closed_forms(seed):
    rng = np.random.default_rng(seed)
    overrides = dict(l2=rng.uniform(0.1, 1), l3=rng.uniform(0.05, 1), a=rng.uniform(-0.5, 0.5),
                     b=rng.uniform(0.05, 0.5), r=rng.uniform(0.02, 0.2))
    robot = mm.paper_robot(**overrides)
    out = mm.mazur_outputs(robot)
    for _ in range(20):
        q, _ = random_state(rng, robot)
        det_m, det_r, Phi = (num(x) for x in out.functions["margins"](q))
        want_m, want_r = paper_dets(q, robot.params)
        np.testing.assert_allclose([det_m.item(), det_r.item()], [want_m, want_r], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(Phi), want_m * want_r, rtol=1e-9, atol=1e-13)


def test_Phi_maps_z_to_output_rates_and_is_block_triangular(robot, rng):
    out = mm.mazur_outputs(robot)
    for _ in range(20):
        q, z = random_state(rng, robot)
        qdot = num(robot.dynamics.G(q)) @ z
        h = 1e-6
        y_rate = (num(out.functions["y"](q + h * qdot)) - num(out.functions["y"](q - h * qdot))) / (2 * h)
        Phi = num(out.functions["Phi"](q))
        np.testing.assert_allclose(Phi @ z, y_rate.ravel(), atol=1e-8)
        np.testing.assert_array_equal(Phi[2:, :2], 0)
        Phi_rate = (num(out.functions["Phi"](q + h * qdot)) - num(out.functions["Phi"](q - h * qdot))) / (2 * h)
        np.testing.assert_allclose(num(out.functions["Phi_dot_z"](q, z)).ravel(), Phi_rate @ z, atol=1e-7)


def test_world_output_is_the_papers_y1(robot, rng):
    out, P = mm.mazur_outputs(robot), robot.params
    for _ in range(10):
        q, _ = random_state(rng, robot)
        x, y, th, t1, t3 = q[0], q[1], q[2], q[5], q[7]
        want = [x + P.a * np.cos(th) + P.l2 * np.cos(th + t1) + P.l3 * np.cos(th + t1) * np.cos(t3),
                y + P.a * np.sin(th) + P.l2 * np.sin(th + t1) + P.l3 * np.sin(th + t1) * np.cos(t3)]
        np.testing.assert_allclose(num(out.functions["y"](q)).ravel()[:2], want, atol=1e-14)


def test_paper_initial_configuration():
    scenario = mm.paper_scenario()
    y = num(scenario.controller.outputs.functions["y"](scenario.q0)).ravel()
    P = scenario.robot.params
    np.testing.assert_allclose(y, [P.a, P.l2, P.a, P.l2, 0.0], atol=1e-15)  # "(a, l2)" in the paper


def test_yamamoto_yun_regular_everywhere_but_the_axle(robot, rng):
    out = mm.yamamoto_yun_outputs(robot, q_r_ref=[0.3, 0.0, 0.5])
    P = robot.params
    x_ref = P.a + (P.l2 + P.l3 * np.cos(0.5)) * np.cos(0.3)
    for _ in range(20):
        q, _ = random_state(rng, robot)
        det_m, det_r, Phi = (num(x) for x in out.functions["margins"](q))
        np.testing.assert_allclose(det_m.item(), -2 * x_ref / P.b, rtol=1e-12)
        np.testing.assert_allclose(Phi[2:, 2:], np.eye(3))
    on_axle = mm.yamamoto_yun_outputs(robot, q_r_ref=[np.pi, 0.0, np.arccos((P.a - P.l2) / P.l3)])
    assert abs(float(on_axle.functions["margins"](np.zeros(8))[0])) < 1e-12
    with pytest.raises(ValueError, match="q_r_ref"):
        mm.yamamoto_yun_outputs(robot, q_r_ref=[0.0, np.nan, 0.0])


def test_margins_batch_matches_numpy_svd(robot, rng):
    out = mm.mazur_outputs(robot)
    Q, _ = random_state(rng, robot, n=50)
    m = out.margins(Q)
    for k in (0, 17, 49):
        s = np.linalg.svd(num(out.functions["Phi"](Q[k])), compute_uv=False)
        assert m["sigma_min"][k] == pytest.approx(s[-1], rel=1e-12)
        assert m["cond"][k] == pytest.approx(s[0] / s[-1], rel=1e-12)
        assert m["det_Phi_m"][k] == pytest.approx(paper_dets(Q[k], robot.params)[0], rel=1e-12)
    single = out.margins(Q[3])
    assert np.ndim(single["sigma_min"]) == 0
    with pytest.raises(ValueError, match="shape"):
        out.margins(np.zeros((3, 7)))
    with pytest.raises(ValueError, match="finite"):
        out.margins(np.full(8, np.nan))


def test_output_map_refuses_non_triangular_choices(robot):
    expr = lambda k: mm.Expression(lambda r: r.q[k], tuple(f"q{i}" for i in range(k.start, k.stop)))  # noqa: E731
    with pytest.raises(mm.OutputSpecificationError, match="q_r only"):
        mm.output_map(robot, y1=expr(slice(0, 2)), y2=expr(slice(2, 5)))
    with pytest.raises(mm.OutputSpecificationError, match="y1 needs 2 entries"):
        mm.output_map(robot, y1=expr(slice(0, 3)), y2=expr(slice(5, 8)))


@pytest.mark.parametrize("choice", [mm.mazur_outputs, lambda r: mm.yamamoto_yun_outputs(r, [0.3, 0.0, 0.5])])
def test_pose_invariant_determinants_equal_the_full_ones(robot, rng, choice):
    out = choice(robot)
    for _ in range(30):
        q, _ = random_state(rng, robot)
        q[:5] = rng.uniform(-10, 10, 5)  # any pose, any wheel angles
        full = [float(v) for v in out.functions["margins"](q)[:2]]
        np.testing.assert_allclose([float(v) for v in out.functions["dets"](q)], full, rtol=1e-12, atol=1e-14)
    assert out.functions["dets"].n_instructions() < out.functions["margins"].n_instructions()
