"""Integral action for the static law: third-order closed form, band, anti-windup, the mismatch offset removed."""
import warnings

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.control import closed_form_error
from tests.test_robustness import scaled_plant


@pytest.fixture(scope="module")
def paper():
    return mm.paper_scenario()


def integral(paper, Ki=300.0, band=None, policy=None):
    return mm.IntegralController(paper.robot, paper.controller.outputs, 100.0, 100.0, Ki,
                                 policy or mm.RegularityPolicy(), band)


def run(paper, controller, t_final, plant=None, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mm.OvershootWarning)
        return mm.simulate(plant or paper.robot, controller, paper.trajectory, t_final, paper.q0, paper.z0, **kw)


def test_poles_and_hurwitz_gains(paper):
    poles = integral(paper).poles()[0]
    np.testing.assert_allclose(np.poly(poles), [1, 100, 100, 300], rtol=1e-12)
    assert np.all(poles.real < 0) and np.abs(poles.imag).max() > 1  # the slow oscillatory pair near −0.5
    assert -0.6 < poles[np.argmax(poles.real)].real < -0.4


@pytest.mark.parametrize("Ki, words", [(1e4, "K2·K1 > K0"), (2e4, "K2·K1 > K0"), (0.0, "K0"), (-1.0, "K0")])
def test_gains_that_are_not_hurwitz_are_refused(paper, Ki, words):
    with pytest.raises(ValueError, match=words):
        integral(paper, Ki)  # K_d K_p = 1e4: equality is marginal, refused too


def test_the_exact_model_follows_the_third_order_closed_form(paper):
    """e⃛ + K_d ë + K_p ė + K_i e = 0 from e(0), ė(0) and ξ(0) = 0; CVODES at 1e-12."""
    c = integral(paper)
    r = run(paper, c, 1.0, method="cvodes")
    assert r.completed
    np.testing.assert_array_equal(r.controller_state[0], 0.0)
    cf = c.closed_form(r)
    assert np.abs(r.e - cf).max() < 1e-8
    pd = closed_form_error(r.e[0], r.e_dot[0], 100.0, 100.0, r.t)
    assert np.abs(r.e - pd).max() > 1e-3  # a different law: the third-order dynamics show
    np.testing.assert_allclose(r.controller_state[-1], np.trapezoid(r.e, r.t, axis=0), atol=1e-6)


def test_outside_the_band_the_law_is_the_pd_law(paper):
    """band 0.05: X, Y, x_p, y_p (e0 = 0.2, 0.3, −0.3, 0.6) start outside it and follow (19)'s
    closed form with ξ = 0 until they enter (X, Y, x_p within 2 s); z_p (e0 = 0) integrates from the
    start. (With band 0.15 or 0.25 the third-order transients from the entries take the arm to
    θ3 = 0, a singular arm, at 1.1–1.3 s: the run stops there.)"""
    c = integral(paper, band=0.05)
    r = run(paper, c, 2.0, method="cvodes")
    assert r.completed
    pd = closed_form_error(r.e[0], r.e_dot[0], 100.0, 100.0, r.t)
    outside = np.abs(r.e[0]) >= 0.05
    assert outside.sum() == 4
    entered = 0
    for i in np.flatnonzero(outside):
        k = np.argmin(np.abs(r.e[:, i]) >= 0.05) or r.t.size  # first sample inside the band
        assert np.abs(r.e[:k, i] - pd[:k, i]).max() < 1e-8
        assert np.abs(r.controller_state[:k, i]).max() < 1e-20  # CVODES rounding only
        if k < r.t.size - 10:
            entered += 1
            assert np.abs(r.e[k + 10:, i] - pd[k + 10:, i]).max() > 1e-6  # then it integrates
    assert entered == 3


def test_anti_windup_freezes_the_integrator_while_a_limit_is_active(paper):
    limits = (60.0, 60.0, 20.0, 20.0, 3.0)
    c = integral(paper, policy=mm.RegularityPolicy(torque_limits=limits, on_torque_limit="qp"))
    yd, yd_dot, yd_ddot = (a[0] for a in paper.trajectory(np.array([0.0])))
    u, xi_dot = c.torque(paper.q0, paper.z0, np.zeros(5), yd, yd_dot, yd_ddot)
    assert np.any(np.abs(u) >= np.array(limits))  # the paper's start asks 3.6× the wheel limit
    np.testing.assert_array_equal(xi_dot, 0.0)
    free = integral(paper)
    _, xi_dot = free.torque(paper.q0, paper.z0, np.zeros(5), yd, yd_dot, yd_ddot)
    np.testing.assert_allclose(xi_dot, np.asarray(paper.controller.outputs.functions["y"](paper.q0)).ravel() - yd,
                               rtol=0, atol=1e-15)


def test_complex_third_order_poles_warn_in_the_preflight(paper):
    with pytest.warns(mm.OvershootWarning, match="complex roots"):
        mm.simulate(paper.robot, integral(paper), paper.trajectory, 0.01, paper.q0, paper.z0, method="rk4")


@pytest.mark.slow
def test_the_mass_mismatch_offset_is_removed(paper):
    """Every inertia ×0.8: the PD law leaves e_z = (1 − f) g / K_p = 1.96 cm; K_i = 300 brings it
    below 1 mm at 10 s (measured 2.2 µm at 10 s, 1.02 mm at 5 s)."""
    plant = scaled_plant(0.8)
    r = run(paper, integral(paper, 300.0), 10.0, plant=plant, method="rk4")
    assert r.completed
    assert abs(r.e[-1, 4]) < 1e-4
    pd = run(paper, paper.controller, 10.0, plant=plant, method="rk4")
    assert pd.e[-1, 4] == pytest.approx(0.2 * 9.81 / 100, rel=0.01)


def test_a_scenario_file_with_ki_builds_the_integral_law():
    from mm_casadi.scenario_file import load_document
    from tests.test_scenario_file import paper_document

    doc = paper_document()
    doc["controller"]["Ki"] = 300.0
    controller = load_document(doc).scenario.controller
    assert isinstance(controller, mm.IntegralController) and controller.Ki.tolist() == [300.0] * 5
    doc["controller"]["Ki"] = 2e4
    with pytest.raises(mm.ScenarioFileError, match="controller"):
        load_document(doc)


def test_the_cli_takes_ki_and_reports_the_third_order_closed_form(tmp_path):
    import json

    from mm_casadi.cli import main

    assert main(["simulate", "--ki", "300", "--t-final", "0.5", "--no-figures", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["Ki"] == [300.0] * 5 and summary["max_deviation_from_closed_form"] < 1e-8
