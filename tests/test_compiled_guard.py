"""The compiled single-call path: its singular guard at the threshold, deterministically, and
torques that belong to the caller (a later call does not change them)."""
import numpy as np
import pytest

import mm_casadi as mm


def theta3_for_arm_margin(P, target):
    """θ3 near 0⁻ with the arm margin ``sign(D)·√|D| = target``, ``D = det Φ_r = −l3 sin θ3
    (l2 + l3 cos θ3)`` (the paper's closed form), by Newton's method on D."""
    D = np.sign(target) * target**2
    theta3 = -D / (P.l3 * (P.l2 + P.l3))
    for _ in range(50):
        f = -P.l3 * np.sin(theta3) * (P.l2 + P.l3 * np.cos(theta3)) - D
        df = -P.l3 * (np.cos(theta3) * (P.l2 + P.l3 * np.cos(theta3)) - P.l3 * np.sin(theta3) ** 2)
        theta3 -= f / df
    return theta3


def theta1_for_platform_margin(P, target, theta3):
    """θ1 with the output point ``x_p = (l2 + l3 cos θ3) cos θ1 + a = target`` m ahead of the axle."""
    return np.arccos((target - P.a) / (P.l2 + P.l3 * np.cos(theta3)))


def state_at(P, condition, margin):
    q = np.array([0.3, -0.2, 0.4, 1.0, -2.0, np.pi / 2, 0.1, -np.pi / 2])
    if condition == "arm":
        q[7] = theta3_for_arm_margin(P, margin)
    else:
        q[5] = theta1_for_platform_margin(P, margin, q[7])
    return q


@pytest.mark.parametrize("condition", ["platform", "arm"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_guard_refuses_just_below_the_threshold_and_serves_just_above(compiled, condition, sign):
    """|margin| = threshold·(1 ∓ 1e-6): refused below, by C as by Python, with the condition
    named; served above, with the Python law's torque. A guard loosened or tightened by more
    than one part in a million fails."""
    controller = compiled.controller
    P = controller.robot.params
    names = controller.outputs.condition_names
    index = names.index(condition)
    threshold = float(controller.thresholds[index])
    desired = [np.array([0.1, 0.2, 0.3, -0.2, 0.05]), np.full(5, 0.3), np.full(5, -0.2)]
    z = np.array([0.2, -0.1, 0.3, 0.05, -0.4])
    for factor, regular in ((1 - 1e-6, False), (1 + 1e-6, True)):
        q = state_at(P, condition, sign * factor * threshold)
        margins = compiled.margins_batch(q[None, :], sigma_min=False)
        np.testing.assert_allclose(margins[condition][0], sign * factor * threshold, rtol=1e-10)
        for other in names:
            if other != condition:
                assert abs(margins[other][0]) > 3 * float(controller.thresholds[names.index(other)])
        if regular:
            want = controller.torque(q, z, *desired)
            got = compiled.torque(q, z, *desired)
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        else:
            with pytest.raises(mm.SingularConfigurationError) as python:
                controller.torque(q, z, *desired)
            with pytest.raises(mm.SingularConfigurationError) as c:
                compiled.torque(q, z, *desired)
            assert python.value.condition == c.value.condition == condition
            assert c.value.threshold == threshold


def test_a_returned_torque_does_not_change_on_the_next_call(compiled):
    scenario = mm.paper_scenario()
    first_state = (scenario.q0, scenario.z0, *scenario.trajectory(0.0))
    second_state = (scenario.q0 + 0.01, scenario.z0 + 0.1, *scenario.trajectory(0.5))
    u1 = compiled.torque(*first_state)
    kept = u1.copy()
    u2 = compiled.torque(*second_state)
    np.testing.assert_array_equal(u1, kept)
    assert np.abs(u2 - u1).max() > 1e-3  # the second call did compute something else
    np.testing.assert_allclose(u1, scenario.controller.torque(*first_state), rtol=1e-10)
    U1 = compiled.torque_batch(*(np.tile(v, (3, 1)) for v in first_state))
    kept = U1.copy()
    compiled.torque_batch(*(np.tile(v, (3, 1)) for v in second_state))
    np.testing.assert_array_equal(U1, kept)
