"""The regularity policy: thresholds in physical units, NaN is singular, torque limits refused or saturated."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.margins import first_singular, singular

LIMITS = (60.0, 60.0, 20.0, 20.0, 3.0)  # the README's saturation set [N m, N m, N m, N, N m]


def test_singular_is_below_threshold_or_nan():
    m = np.array([[0.5, 0.02], [0.01, 0.5], [np.nan, 1.0], [-0.5, -0.011]])
    np.testing.assert_array_equal(singular(m, [0.02, 0.011]),
                                  [[False, False], [True, False], [True, False], [False, False]])
    assert first_singular(m, [0.02, 0.011]) == (1, 0)
    assert first_singular(m[[0, 3]], [0.02, 0.011]) is None


def test_policy_validates_and_resolves_thresholds():
    out = mm.mazur_outputs(mm.paper_robot())
    np.testing.assert_array_equal(mm.RegularityPolicy().thresholds(out.conditions), [0.02, 0.01])
    np.testing.assert_array_equal(mm.RegularityPolicy(arm=0.05).thresholds(out.conditions), [0.02, 0.05])
    for bad in (dict(platform=0.0), dict(arm=np.nan), dict(torque_limits=(1, -1)), dict(on_torque_limit="clip")):
        with pytest.raises(ValueError):
            mm.RegularityPolicy(**bad)
    with pytest.raises(ValueError, match="5 values"):
        mm.DecouplingController(out.robot, out, 1, 1, policy=mm.RegularityPolicy(torque_limits=(1, 2)))


def test_axle_distance_margin_refuses_the_end_effector_near_the_axle():
    """0.11 mm from the axle gave 1.5e4 N m without complaint with one absolute threshold on
    det Φ_m; the policy's 2 cm refuses it, naming the distance in metres."""
    robot = mm.paper_robot()
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    P = robot.params
    q = np.r_[0, 0, 0, 0, 0, np.pi, 0.1, -np.arccos((P.a - P.l2 - 1.1e-4) / P.l3)]  # x_p = 1.1e-4 m
    with pytest.raises(mm.SingularConfigurationError, match=r"platform margin \|1.100e-04\| m < 2.000e-02 m") as info:
        controller.torque(q, np.ones(5), np.zeros(5), np.zeros(5), np.zeros(5))
    assert "wheel axle" in str(info.value)


@pytest.fixture(scope="module")
def paper():
    return mm.paper_scenario(t_final=2.0)


def with_policy(scenario, **policy):
    controller = mm.DecouplingController(scenario.robot, scenario.controller.outputs, scenario.controller.Kp,
                                         scenario.controller.Kd, policy=mm.RegularityPolicy(**policy))
    return mm.Scenario(scenario.robot, controller, scenario.trajectory, scenario.q0, scenario.z0, scenario.t_final)


def test_torque_limits_refuse_or_saturate_one_law_sample(paper):
    q, z, yd = paper.q0, paper.z0, paper.trajectory(0.0)
    free = paper.controller.torque(q, z, *yd)
    assert np.any(np.abs(free) > LIMITS)  # the paper's start asks for more than the set allows
    refusing = with_policy(paper, torque_limits=LIMITS).controller
    with pytest.raises(mm.TorqueLimitError, match="tau_R|tau_L|tau_1|f_2|tau_3") as info:
        refusing.torque(q, z, *yd)
    i = refusing.robot.u_names.index(info.value.actuator)
    assert abs(free[i]) > LIMITS[i] and info.value.value == pytest.approx(free[i])
    saturating = with_policy(paper, torque_limits=LIMITS, on_torque_limit="saturate").controller
    np.testing.assert_array_equal(saturating.torque(q, z, *yd), np.clip(free, -np.array(LIMITS), LIMITS))


@pytest.mark.parametrize("control_period", [None, 1e-3])
def test_simulations_stop_at_a_refused_torque_and_clip_a_saturated_one(paper, control_period):
    refusing = with_policy(paper, torque_limits=LIMITS)
    with pytest.raises(mm.TorqueLimitError, match="at t = 0 s"):  # the paper's start needs 218 N m
        refusing.run(method="rk4", control_period=control_period, preflight=False)
    # gentler gains: 14.7 N holds the prismatic joint at the start, 17.0 N at the peak
    gentle = with_policy(mm.paper_scenario(Kp=4.0, Kd=4.0, t_final=2.0), torque_limits=(10, 10, 10, 16, 3))
    r = gentle.run(method="rk4", control_period=control_period, preflight=False)
    assert r.event.condition == "torque_limit" and "torque limit" in r.event.message and r.event.time > 0
    assert np.all(np.abs(r.u) <= np.array((10, 10, 10, 16, 3)) + 1e-12)  # nothing beyond was applied
    saturating = with_policy(paper, torque_limits=LIMITS, on_torque_limit="saturate")
    s = saturating.run(method="rk4", control_period=control_period, preflight=False)
    clipped = paper.run(method="rk4", control_period=control_period, u_max=LIMITS, preflight=False)
    assert s.completed and np.abs(s.u).max(axis=0) == pytest.approx(np.abs(clipped.u).max(axis=0))
    np.testing.assert_array_equal(s.q, clipped.q)  # the policy's saturation is the u_max clip


def test_a_margin_that_changes_sign_between_two_samples_stops_the_run():
    """The arm margin ``sign(D)·√|D|``, ``D = −l3 sin θ3 (l2 + l3 cos θ3)``, from +0.21 m to
    −0.21 m within one step (θ3 = −0.5 → +0.5 rad): both samples are 20× the threshold, so only
    the sign change shows that the motion went through the singular θ3 = 0."""
    from mm_casadi.stops import StopRules

    robot = mm.paper_robot()
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), 100, 100)
    P = robot.params
    X = np.zeros((robot.nq + robot.nz, 3))
    X[:robot.nq] = np.c_[[0, 0, 0, 0, 0, np.pi / 2, 0.1, -0.5]] * np.ones(3)
    X[7] = [-0.5, -0.45, 0.5]  # θ3 [rad]
    arm = np.sign(-np.sin(X[7]) * (P.l2 + P.l3 * np.cos(X[7]))) * np.sqrt(P.l3 * np.abs(np.sin(X[7]))
                                                                         * (P.l2 + P.l3 * np.cos(X[7])))
    assert arm[1] > 0.2 and arm[2] < -0.2  # by hand: well above the 1 cm threshold on both sides
    rules = StopRules(robot, controller)
    previous = rules.margins(X[:, :1])[0]
    stop = rules.first(X[:, 1:], np.array([0.01, 0.02]), previous)
    assert stop is not None, "a sign change of the arm margin went unnoticed"
    index, event = stop
    assert index == 1 and event.condition == "arm" and event.time == 0.02
