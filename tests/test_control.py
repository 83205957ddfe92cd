"""Controller: decoupling ÿ = ζ, fast vs matrix form vs Section 3's Lie law, singular refusals."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from conftest import comfortably_regular, random_state


def num(x):
    return np.array(x, dtype=float)


@pytest.fixture(scope="module")
def controller():
    robot = mm.paper_robot(actuator_limits=None)  # the law at random states: torques of any size
    return mm.DecouplingController(robot, mm.mazur_outputs(robot), Kp=[100, 50, 20, 10, 5], Kd=[100, 20, 9, 7, 3])


def regular_samples(rng, controller, n):
    out = []
    while len(out) < n:
        q, z = random_state(rng, controller.robot)
        if comfortably_regular(controller, q):
            out.append((q, z, *rng.normal(size=(3, 5))))
    return out


def test_law_decouples_outputs(controller, rng):
    """Apply u to the model's forward dynamics: ÿ = Φ̇z + Φż must equal ζ of (19)."""
    robot, out = controller.robot, controller.outputs
    for q, z, yd, yd_dot, yd_ddot in regular_samples(rng, controller, 40):
        u = controller.torque(q, z, yd, yd_dot, yd_ddot)
        _, zdot = robot.dynamics.forward(q, z, u)
        Phi, y = num(out.functions["Phi"](q)), num(out.functions["y"](q)).ravel()
        y_ddot = num(out.functions["Phi_dot_z"](q, z)).ravel() + Phi @ num(zdot).ravel()
        zeta = yd_ddot - controller.Kd * (Phi @ z - yd_dot) - controller.Kp * (y - yd)
        np.testing.assert_allclose(y_ddot, zeta, rtol=1e-8, atol=1e-8)


def test_fast_form_equals_matrix_form(controller, rng):
    for args in regular_samples(rng, controller, 100):
        fast, dense = num(controller.law(*args)).ravel(), num(controller.law_matrix_form(*args)).ravel()
        np.testing.assert_allclose(fast, dense, rtol=1e-10, atol=1e-10 * np.abs(dense).max())


def test_lie_law_equals_two_loop_law(controller, rng):
    system = mm.mobile_manipulator_system(controller.outputs)
    samples = [np.concatenate(s[:2]) for s in regular_samples(rng, controller, 3)]
    rho = mm.relative_degrees(system, samples=samples)
    assert rho == [1, 1, 1, 1, 1]
    yd, yd_dot, yd_ddot = (ca.SX.sym(n, 5) for n in ("yd", "yd_dot", "yd_ddot"))
    x = system.x
    y_dot = mm.lie_derivative(system.h, system.f, x)  # L_f h = Φ z
    zeta = yd_ddot - controller.Kd * (y_dot - yd_dot) - controller.Kp * (system.h - yd)
    u_lie = ca.Function("u_lie", [x, yd, yd_dot, yd_ddot], [mm.linearising_law(system, rho, zeta)])
    for q, z, *desired in regular_samples(rng, controller, 50):
        want = num(controller.law(q, z, *desired)).ravel()
        got = num(u_lie(np.concatenate([q, z]), *desired)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    D = ca.Function("D", [x], [mm.decoupling_matrix(system, rho)])
    q, z, *_ = regular_samples(rng, controller, 1)[0]
    Dq = num(D(np.concatenate([q, z])))
    Phi = num(controller.outputs.functions["Phi"](q))
    Qs, Bs = num(controller.robot.dynamics.Q_star(q)), num(controller.robot.dynamics.B_star(q))
    np.testing.assert_allclose(Dq, Phi @ np.linalg.solve(Qs, Bs), rtol=1e-10, atol=1e-12)


def test_relative_degrees_of_a_known_system():
    x = ca.SX.sym("x", 3)
    f = ca.vertcat(x[1], x[2] * 0 + ca.sin(x[0]), 0)
    g = ca.vertcat(ca.horzcat(0, 0), ca.horzcat(1, 0), ca.horzcat(0, 1))
    system = mm.AffineSystem(x, f, g, ca.vertcat(x[0], x[2]))
    assert mm.relative_degrees(system) == [1, 0]
    with pytest.raises(ValueError, match="vanishes"):
        mm.relative_degrees(mm.AffineSystem(x, ca.SX.zeros(3), g, x[0] * 0 + 1))
    with pytest.raises(ValueError, match="need f"):
        mm.AffineSystem(x, ca.SX.zeros(2), g, x[0])


@pytest.mark.parametrize("q_arm, condition", [
    ((0.0, 0.1, 0.0), "arm"),           # θ3 = 0: arm singular
    ((0.3, 0.1, np.pi), "arm"),         # θ3 = π
    ((np.pi, 0.1, 0.0), "platform"),  # θ1, θ3 reset below so that x_p = 0
])
def test_torque_refuses_singular_configurations(controller, q_arm, condition):
    P = controller.robot.params
    q = np.r_[0.1, -0.2, 0.3, 0, 0, q_arm]
    if condition == "platform":  # place the end-effector on the wheel axis: x_p = 0
        q[5] = np.pi
        q[7] = -np.arccos((P.a - P.l2) / P.l3)
    with pytest.raises(mm.SingularConfigurationError, match=condition) as info:
        controller.torque(q, np.ones(5), np.zeros(5), np.zeros(5), np.zeros(5))
    assert info.value.condition == condition and isinstance(info.value, ValueError)


@pytest.mark.parametrize("name, value", [
    ("q", np.zeros(7)), ("q", np.full(8, np.nan)), ("z", np.zeros((5, 2))), ("yd", "abc"),
    ("yd_dot", [1, 2, 3, 4, np.inf]), ("yd_ddot", None),
])
def test_torque_validates_arguments_by_name(controller, name, value):
    args = dict(q=mm.paper_scenario().q0, z=np.zeros(5), yd=np.zeros(5), yd_dot=np.zeros(5),
                yd_ddot=np.zeros(5))
    args[name] = value
    with pytest.raises(ValueError, match=name):
        controller.torque(**args)


@pytest.mark.parametrize("kwargs, name", [
    (dict(Kp=-1), "Kp"), (dict(Kd=np.nan), "Kd"), (dict(Kp=[1, 2, 3]), "Kp"), (dict(Kd=0), "Kd"),
    (dict(policy=mm.RegularityPolicy), "policy"),
])
def test_controller_validates_gains(kwargs, name):
    robot = mm.paper_robot()
    full = dict(Kp=1.0, Kd=1.0) | kwargs
    with pytest.raises(ValueError, match=name):
        mm.DecouplingController(robot, mm.mazur_outputs(robot), **full)


def test_controller_refuses_outputs_of_another_robot():
    with pytest.raises(ValueError, match="controller's robot"):
        mm.DecouplingController(mm.paper_robot(), mm.mazur_outputs(mm.paper_robot()), 1, 1)


@pytest.mark.parametrize("Kp, Kd, atol", [  # measured: 1.8e-15, 2.4e-15, 2.4e-15, 4.5e-14, 6.9e-14
    (100, 100, 1e-14), (25, 10, 1e-14), (16, 8, 1e-14), (16 * (1 - 1e-13), 8, 1.5e-13), (4, 1e3, 2e-13)])
@pytest.mark.slow
def test_closed_form_error_is_the_matrix_exponential(Kp, Kd, atol):
    """Real, complex, repeated, all but repeated (taken as repeated: the branch's edge) and
    stiff roots, against (e, ė)(t) = expm(A t)(e0, ė0) with A = [[0, 1], [−K_p, −K_d]]."""
    from scipy.linalg import expm

    t = np.linspace(0, 2, 201)
    e0, e_dot0 = np.array([0.3, -1.0]), np.array([2.0, 0.5])
    e = mm.closed_form_error(e0, e_dot0, Kp, Kd, t)
    A = np.array([[0.0, 1.0], [-Kp, -Kd]])
    reference = np.einsum("nj,ij->ni", expm(A * t[:, None, None])[:, 0, :], np.c_[e0, e_dot0])
    np.testing.assert_allclose(e, reference, rtol=0, atol=atol)
