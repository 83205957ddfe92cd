"""The ControlLaw contract, shared by every law (parametrised over law types): the closed loop
against the law's own closed-form error dynamics, the sampled loop, compiled parity where the law
compiles, pre-flight refusals; and the interface's hooks (parameters and thresholds by name, the
law's state, trajectory terms, a stage that is not SX, hybrid laws)."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from law_integral import IntegralLaw


def _car_robot():
    P = mm.RobotParameters()
    arm = mm.RTRArm(a=0.3, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)
    return mm.build_model("rtr_car", mm.CarLikePlatform(), arm, P.g, P)


def _circle():
    t = ca.SX.sym("t")
    return mm.DesiredTrajectory(t, ca.vertcat(0.55 + 2 * ca.sin(0.3 * t), 2 * (1 - ca.cos(0.3 * t)), 0.55,
                                              -0.1 * ca.cos(t), 0.05 * ca.sin(t)), "circle")


def _static():
    s = mm.paper_scenario(actuator_limits=None)  # the law at perturbed states: torques of any size
    return s.controller, s.trajectory, s.q0, s.z0, None


def _integral():
    s = mm.paper_scenario(actuator_limits=None)
    law = IntegralLaw(s.robot, s.controller.outputs, 200.0, 300.0, 30.0)
    return law, s.trajectory, s.q0, s.z0, np.full(law.n_state, 0.01)


def _extended():
    robot = _car_robot()
    law = mm.ExtendedController(robot, mm.mazur_outputs(robot), 24.0, 26.0, 9.0)
    q0 = np.zeros(robot.nq)
    q0[:4] = [0.02, -0.03, 0.0, 0.2]
    q0[robot.n_platform:] = robot.arm.inverse_kinematics([0.55, -0.1, 0.0])[0]
    return law, _circle(), q0, np.r_[0.6, np.zeros(robot.nz - 1)], [0.1, 0.0, 0.0, -0.2]


LAWS = {"static": _static, "integral": _integral, "extended": _extended}


@pytest.fixture(scope="module", params=sorted(LAWS))
def case(request):
    return LAWS[request.param]()


def test_every_law_is_a_control_law_with_named_parameters(case):
    law, trajectory, q0, z0, state0 = case
    assert isinstance(law, mm.ControlLaw)
    assert tuple(law.parameters) == law.parameter_names and len(law.parameter_names) == law.error_order
    assert law.poles().shape == (law.outputs.ny, law.error_order)
    assert np.all(law.poles().real < 0)  # the gains are Hurwitz
    f = law.symbolic_law
    n_terms = len(law.trajectory_terms)
    assert f.n_in() == 3 + n_terms + len(law.parameter_names) and f.name_out() == ["u", "xi_dot", "margins"]
    assert f.size1_in(2) == law.n_state == f.size1_out(1)
    assert f.size1_out(2) == len(law.conditions) == len(law.thresholds)
    names = [c.name for c in law.conditions]
    assert law.threshold(names[0]) == law.thresholds[0]
    with pytest.raises(KeyError, match="no condition 'nope'"):
        law.threshold("nope")
    np.testing.assert_array_equal(law.initial_state(), np.zeros(law.n_state))
    with pytest.raises(ValueError, match="state0"):
        law.initial_state(np.zeros(law.n_state + 1))
    # the reference gives the terms the law declares, by name and size
    ref = law.reference(trajectory)
    assert ref.name_out() == [t.name for t in law.trajectory_terms]
    assert [ref.size1_out(i) for i in range(ref.n_out())] == [t.size for t in law.trajectory_terms]
    # feedback on numbers: the torque is finite and the margins are the law's conditions at q0
    u, xi_dot, margins = law.feedback(q0, z0, law.initial_state(state0), 0.0, trajectory)
    assert np.all(np.isfinite(np.asarray(u))) and np.asarray(xi_dot).size == law.n_state
    np.testing.assert_allclose(np.asarray(margins).ravel(),
                               np.asarray(law.outputs.functions["conditions"](q0, z0)).ravel(), rtol=1e-12)


@pytest.mark.slow
def test_closed_loop_errors_equal_the_laws_closed_form(case):
    law, trajectory, q0, z0, state0 = case
    result = mm.simulate(law.robot, law, trajectory, 1.0, q0, z0, state0=state0)
    assert result.completed and np.abs(result.e[0]).max() > 1e-2  # a real transient
    if law.n_state:
        np.testing.assert_allclose(result.controller_state[0], law.initial_state(state0))
    deviation = np.abs(result.e - law.closed_form(result, trajectory)).max()
    assert deviation < 1e-8, deviation


@pytest.mark.slow
def test_sampled_loop_approaches_the_closed_form_with_the_period(case):
    law, trajectory, q0, z0, state0 = case
    deviations = []
    for period in (4e-3, 1e-3):
        result = mm.simulate(law.robot, law, trajectory, 0.2, q0, z0, state0=state0, method="rk4", dt=1e-3,
                             control_period=period)
        assert result.completed and result.method == "sampled_rk4"
        deviations.append(np.abs(result.e - law.closed_form(result, trajectory)).max())
    # a zero-order hold of period T deviates by O(T): four times shorter, about four times closer
    assert deviations[1] < deviations[0] / 2.5, deviations
    assert deviations[1] < 0.05 * np.abs(result.e).max(), deviations


@pytest.mark.slow
def test_compiled_law_equals_python(case, rng):
    law, trajectory, q0, z0, state0 = case
    compiled = mm.compiled_for(law, trajectory)  # a law with a state of its own too: x = (q, z, ξ)
    reference = law.reference(trajectory)
    for t in rng.uniform(0, 5, 10):
        q = q0 + rng.normal(0, 0.05, q0.size)
        z = z0 + rng.normal(0, 0.1, z0.size)
        xi = law.initial_state(state0)
        terms = reference(t)
        terms = [np.asarray(v, float).ravel() for v in (terms if isinstance(terms, (list, tuple)) else [terms])]
        u_python, xi_dot, _ = (np.asarray(v, float).ravel() for v in law.feedback(q, z, xi, t, trajectory))
        if law.n_state:
            u, xi_dot_c = compiled.torque(q, z, xi, *terms)
            np.testing.assert_allclose(xi_dot_c, xi_dot, rtol=1e-12, atol=1e-10)
        else:
            u = compiled.torque(q, z, *terms)
        np.testing.assert_allclose(u, u_python, rtol=1e-12, atol=1e-10)


def _unreachable(case):
    """A reference the law's task check refuses: the arm's target 2 m ahead (out of reach), or a
    platform that slows to a stop (the extended law is singular at rest)."""
    law, trajectory, *_ = case
    t = ca.SX.sym("t")
    if isinstance(law, mm.ExtendedController):
        px, theta = t - 0.1 * t**2, 0 * t
        return mm.DesiredTrajectory(t, ca.vertcat(px + 0.6 * ca.cos(theta), 0.6 * ca.sin(theta), 0.6, 0, 0), "stop"), \
            mm.SingularConfigurationError
    yd = trajectory.function(t)[0]
    return mm.DesiredTrajectory(t, ca.vertcat(yd[:2], 2.0, yd[3:]), "too_far"), \
        mm.UnreachableTargetError


@pytest.mark.slow
def test_preflight_refuses_a_task_before_running(case):
    law, _, q0, z0, state0 = case
    reference, error = _unreachable(case)
    t_final = 5.0 if isinstance(law, mm.ExtendedController) else 0.05  # the stop at 4.75 s; out of reach at 0
    with pytest.raises(error):
        mm.simulate(law.robot, law, reference, t_final, q0, z0, state0=state0)
    with pytest.raises(error):  # the sampled loop runs the same pre-flight
        mm.simulate(law.robot, law, reference, t_final, q0, z0, state0=state0, method="rk4", control_period=1e-3)
    # and without the pre-flight the run itself starts (and stops or not: no exception at the start)
    result = mm.simulate(law.robot, law, reference, 0.01, q0, z0, state0=state0, preflight=False)
    assert result.t.size >= 2


# -- hooks that the next laws need ---------------------------------------------------------------

class _MXStage(mm.DecouplingController):
    """The static law followed by a stage that is an MX Function (as a solver stage would be):
    here the identity written in MX, so the closed loop must equal the plain law's."""

    @property
    def final_stage(self):
        u, q, z = ca.MX.sym("u", self.robot.nz), ca.MX.sym("q", self.robot.nq), ca.MX.sym("z", self.robot.nz)
        rest = [ca.MX.sym(f"a{i}", self.symbolic_law.sparsity_in(i)) for i in range(2, self.symbolic_law.n_in())]
        return ca.Function("identity_stage", [u, q, z, *rest], [u])


@pytest.mark.slow
def test_a_stage_that_is_not_sx_runs_unexpanded_and_changes_nothing_here():
    s = mm.paper_scenario(t_final=0.2)
    law = _MXStage(s.robot, s.controller.outputs, 100.0, 100.0)
    assert not law.is_sx and s.controller.is_sx
    staged = mm.simulate(s.robot, law, s.trajectory, 0.2, s.q0, s.z0, method="rk4", dt=1e-3)
    plain = mm.simulate(s.robot, s.controller, s.trajectory, 0.2, s.q0, s.z0, method="rk4", dt=1e-3)
    np.testing.assert_allclose(staged.q, plain.q, atol=1e-12)
    np.testing.assert_allclose(staged.u, plain.u, rtol=1e-10, atol=1e-9)


class _Hybrid(mm.DecouplingController):
    modes = ("start", "tracking")

    @property
    def transitions(self):
        q, z, xi, t = ca.SX.sym("q", self.robot.nq), ca.SX.sym("z", self.robot.nz), ca.SX.sym("xi", 0), ca.SX.sym("t")
        return (mm.Transition("start", "tracking", ca.Function("guard", [q, z, xi, t], [0.5 - t])),)


@pytest.mark.slow
def test_a_hybrid_law_runs_its_modes_in_one_call_and_the_compiled_backends_refuse_it():
    """Two modes with the same law, switching at t = 0.5 s: one call gives the plain run's states
    and inputs (RK4 takes the same steps), the mode per sample and the switch; dop853 refuses."""
    s = mm.paper_scenario()
    law = _Hybrid(s.robot, s.controller.outputs, 100.0, 100.0)
    assert law.hybrid and not s.controller.hybrid
    run = mm.simulate(s.robot, law, s.trajectory, 1.0, s.q0, s.z0, method="rk4", dt=1e-3)
    plain = mm.simulate(s.robot, s.controller, s.trajectory, 1.0, s.q0, s.z0, method="rk4", dt=1e-3)
    assert run.completed and run.modes == ("start", "tracking") and run.t_switch == pytest.approx((0.5,))
    assert run.t.size == plain.t.size and np.all(run.mode == (run.t >= 0.5 - 1e-12))
    np.testing.assert_allclose(run.q, plain.q, atol=1e-12)
    np.testing.assert_allclose(run.u, plain.u, rtol=1e-10, atol=1e-9)
    assert np.abs(run.switches[0].torque_jump).max() < 1e-9  # same law on both sides
    np.testing.assert_array_equal(run.in_mode("tracking").t, run.t[run.mode == 1])
    with pytest.raises(mm.errors.HybridLawError, match="hybrid law .*start, tracking.*does not switch modes"):
        mm.simulate(s.robot, law, s.trajectory, 1.0, s.q0, s.z0, method="dop853")
    with pytest.raises(mm.errors.HybridLawError, match="continuous loops only"):
        mm.simulate(s.robot, law, s.trajectory, 1.0, s.q0, s.z0, method="rk4", control_period=0.01)


def test_a_law_declares_trajectory_terms_that_are_not_output_values():
    """An orientation reference: R_d (9), ω_d (3), α_d (3) from a yaw ψ(t), as a law would declare them."""
    s = mm.paper_scenario()

    class Oriented(mm.DecouplingController):
        @property
        def trajectory_terms(self):
            return super().trajectory_terms + (mm.TrajectoryTerm("R_d", 9), mm.TrajectoryTerm("omega_d", 3, "rad/s"),
                                               mm.TrajectoryTerm("alpha_d", 3, "rad/s^2"))

        def reference(self, trajectory):
            t = trajectory.t
            psi = 0.3 * t**2
            R = ca.vertcat(ca.horzcat(ca.cos(psi), -ca.sin(psi), 0), ca.horzcat(ca.sin(psi), ca.cos(psi), 0),
                           ca.horzcat(0, 0, 1))
            omega = ca.vertcat(0, 0, ca.jacobian(psi, t))
            return ca.Function("oriented", [t], [*trajectory.function(t), ca.reshape(R, 9, 1), omega,
                                                 ca.jacobian(omega, t)], ["t"], [x.name for x in self.trajectory_terms])

    law = Oriented(s.robot, s.controller.outputs, 100.0, 100.0)
    terms = law.reference(s.trajectory)(2.0)
    assert [x.name for x in law.trajectory_terms][3:] == ["R_d", "omega_d", "alpha_d"]
    np.testing.assert_allclose(np.asarray(terms[4]).ravel(), [0, 0, 1.2])  # ψ̇ = 0.6 t
    np.testing.assert_allclose(np.asarray(terms[5]).ravel(), [0, 0, 0.6])  # ψ̈ = 0.6
    R = np.asarray(terms[3]).reshape(3, 3, order="F")
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
