"""Start from rest for the car-like platform: the start-up law regular at v = 0, the switch, the extended law."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.laws.startup import startup_outputs
from tests.test_steerable import car, circle, robot  # noqa: F401 (the car, its arm and the circle task)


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


@pytest.mark.slow
def test_from_rest_the_car_switches_and_follows_the_extended_closed_form(extended, circle):
    """Measured: switch at 0.16 s (v = 0.30 m/s); torque jump 4.5e-6 N m on τ_drive, 3.5e-3 N m on
    τ_steer, 0 on the arm; after the switch |e − third-order closed form| 5e-14."""
    run = mm.start_from_rest(extended, circle, 3.0, ell=0.3, v_switch=0.3, theta0=0.0, q_r0=[-0.4, 0.2, -1.7])
    assert run.startup.z[0, 0] == 0.0 and run.startup.completed
    assert 0 < run.t_switch < 1.0 and run.tracking.completed
    jump = np.abs(run.torque_jump)
    assert jump[0] < 1e-3 and jump[1] < 1e-2 and jump[2:].max() < 1e-6  # the bound stated in the docs
    cf = extended.closed_form(run.tracking, run.shifted)
    assert np.abs(run.tracking.e - cf).max() < 1e-8
    np.testing.assert_array_equal(run.tracking.controller_state[0], run.xi0)
