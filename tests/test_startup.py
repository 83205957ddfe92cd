"""Start from rest for the car-like platform: the hybrid start-up law (start-up mode regular at v = 0,
the switch, the extended law) in one simulate call, from Python, a scenario file and the CLI."""
import json
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.cli import main
from mm_casadi.laws import StartupLaw, reference_pose, startup_outputs
from mm_casadi.scenario_file import load_scenario
from tests.test_steerable import car, circle, robot  # noqa: F401 (the car, its arm and the circle task)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def extended(robot):
    return mm.ExtendedController(robot, mm.mazur_outputs(robot), 24.0, 26.0, 9.0)


def test_the_startup_point_has_det_ell_over_cos_beta_at_rest(robot):
    outputs = startup_outputs(robot, 0.3)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1, 1, robot.nq)
        q[3] = rng.uniform(-0.6, 0.6)  # β
        assert float(outputs.functions["dets"](q)[0]) == pytest.approx(0.3 / np.cos(q[3]), rel=1e-12)
    law = mm.DecouplingController(robot, outputs, 4.0, 4.0)  # exists: regular at v = 0
    u = law.torque(np.r_[np.zeros(8), -0.4, 0.2, -1.7], np.zeros(robot.nz), [1.0, 0.0, 0.4, 0.1, 0.0],
                   np.zeros(5), np.zeros(5))
    assert np.all(np.isfinite(u))


def test_v_switch_must_be_above_v_min(extended, circle):
    with pytest.raises(ValueError, match="must be above the extended law's v_min"):
        mm.start_from_rest(extended, circle, 2.0, v_switch=0.05)


def test_the_startup_law_is_a_hybrid_control_law_with_a_guard_on_v_and_a_reset_to_zdot(robot):
    law = StartupLaw(robot, mm.mazur_outputs(robot), 24.0, 26.0, 9.0, v_switch=0.3)
    assert isinstance(law, mm.ControlLaw) and law.hybrid and law.modes == ("startup", "tracking")
    (switch,) = law.transitions
    q, z, u = np.r_[np.zeros(8), -0.4, 0.2, -1.7], np.r_[0.25, 0.1, 0.0, 0.2, -0.1], np.r_[3.0, 0.1, 0.2, 14.0, 0.0]
    assert float(switch.guard(q, z, np.zeros(4), 0.0)) == pytest.approx(0.05)  # v_switch − v
    assert float(switch.guard(q, z, np.zeros(4), 5.5)) == pytest.approx(-0.5)  # past startup_horizon = 5 s
    zdot = np.asarray(robot.dynamics.forward(q, z, u)[1]).ravel()  # the integrated channels' accelerations
    np.testing.assert_allclose(np.asarray(switch.reset(q, z, np.zeros(4), u)).ravel(),
                               zdot[list(law.extended.integrated)], rtol=1e-12)
    with pytest.raises(KeyError, match="no mode 'cruise'"):
        law.mode_law("cruise", None, q)


@pytest.mark.slow
def test_from_rest_the_car_switches_and_follows_the_extended_closed_form(extended, circle):
    """One simulate call. Measured: switch at 0.16 s (v = 0.30 m/s); torque jump 4.5e-6 N m on
    τ_drive, 3.5e-3 N m on τ_steer, ~1e-17 on the arm; after the switch |e − third-order closed form|
    4.8e-14 m (RK4); the switching state's ξ is ż of the integrated channels under the start-up torque."""
    run = mm.start_from_rest(extended, circle, 3.0, ell=0.3, v_switch=0.3, theta0=0.0, q_r0=[-0.4, 0.2, -1.7])
    assert run.z[0, 0] == 0.0 and run.completed and run.modes == ("startup", "tracking")
    (switch,) = run.switches
    assert 0 < switch.time < 1.0 and (switch.source, switch.target) == ("startup", "tracking")
    k = int(np.flatnonzero(run.mode == 1)[0])
    assert run.t[k] == switch.time and run.z[k, 0] >= 0.3 > run.z[k - 1, 0]  # the first sample with v ≥ v_switch
    jump = np.abs(switch.torque_jump)
    assert jump[0] < 1e-3 and jump[1] < 1e-2 and jump[2:].max() < 1e-6  # the bound stated in the docs
    np.testing.assert_allclose(run.u[k], switch.u_after, rtol=1e-12)
    tracking = run.in_mode("tracking")
    cf = extended.closed_form(tracking, circle)
    assert np.abs(tracking.e - cf).max() < 1e-8
    zdot = np.asarray(extended.robot.dynamics.forward(run.q[k], run.z[k], switch.u_before)[1]).ravel()
    np.testing.assert_allclose(run.controller_state[k], zdot[list(extended.integrated)], rtol=1e-10)
    assert np.all(run.controller_state[:k] == 0.0)  # held during the start-up


@pytest.mark.slow
def test_the_startup_ends_at_its_horizon_whatever_the_speed(robot, circle):
    """startup_horizon = 0.1 s (v_switch is reached at 0.16 s): the switch comes at 0.1 s with
    v below v_switch (above v_min: the extended law takes over and follows its closed form)."""
    law = StartupLaw(robot, mm.mazur_outputs(robot), 24.0, 26.0, 9.0, v_switch=0.3, startup_horizon=0.1)
    q0 = reference_pose(law, circle, 0.0, [-0.4, 0.2, -1.7])
    run = mm.simulate(robot, law, circle, 1.0, q0, np.zeros(robot.nz), method="rk4")
    (switch,) = run.switches
    tracking = run.in_mode("tracking")
    assert switch.time == pytest.approx(0.1) and 0.05 < tracking.z[0, 0] < 0.3 and run.completed
    assert np.abs(tracking.e - law.extended.closed_form(tracking, circle)).max() < 1e-8


@pytest.mark.slow
def test_a_switch_whose_transient_would_slow_below_v_min_is_refused_there(robot, extended, circle):
    """The post-switch pre-flight (:meth:`StartupLaw.check_switch`): switching 1 m ahead of the
    reference pose at v = 0.3 m/s, the closed-form transient brakes the car below v_min (refused,
    naming the speed, measured at 0.27 s) — and the extended law run from that state indeed stops
    on "speed" there (0.265 s); on the reference pose the same switch passes."""
    law = StartupLaw(robot, mm.mazur_outputs(robot), 24.0, 26.0, 9.0, v_switch=0.3)
    (switch,) = law.transitions
    q = reference_pose(law, circle, 0.0, [-0.4, 0.2, -1.7])
    z, xi = np.r_[0.3, np.zeros(robot.nz - 1)], np.zeros(law.n_state)
    law.check_switch(switch, 0.0, q, z, xi, circle, 3.0)  # on the reference pose: v stays above v_min
    ahead = q.copy()
    ahead[0] += 1.0
    with pytest.raises(mm.SingularConfigurationError) as info:
        law.check_switch(switch, 0.0, ahead, z, xi, circle, 3.0)
    assert info.value.condition == "speed"
    run = mm.simulate(robot, extended, circle, 3.0, ahead, z, method="rk4", state0=xi, preflight=False)
    assert run.event is not None and run.event.condition == "speed"
    assert abs(run.event.time - info.value.time) < 0.02  # the pre-flight's grid is 0.01 s


@pytest.mark.slow
def test_the_car_from_rest_example_runs_from_the_file_and_the_cli(tmp_path, capsys):
    """examples/car_from_rest.toml (controller type "startup"): from v = 0 it tracks, switches once
    and follows the closed form after the switch; `--from-rest` on car_like.toml is the same law."""
    run = load_scenario(EXAMPLES / "car_from_rest.toml", {"run.t_final": 3.0})
    assert isinstance(run.scenario.controller, StartupLaw) and np.all(run.scenario.z0 == 0)
    result = run.simulate()
    summary = run.summary(result)
    assert result.completed and len(result.switches) == 1 and summary["max_deviation_from_closed_form"] < 1e-8
    assert abs(result.switches[0].torque_jump[1]) < 5e-2
    assert main(["simulate", "--scenario", str(EXAMPLES / "car_like.toml"), "--from-rest", "--t-final", "1",
                 "--method", "rk4", "--out", str(tmp_path), "--no-figures"]) == 0
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["modes"] == ["startup", "tracking"] and written["switches"][0]["time"] < 1.0
