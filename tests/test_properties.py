"""Property-based tests (hypothesis): model properties, closed forms and C parity for random
parameters and states; random junk into the ctypes wrapper raises, never crashes."""
import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import mm_casadi as mm
from reference import reduced_coriolis_vector

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
angle = st.floats(-np.pi, np.pi)
parameters = st.fixed_dictionaries({
    "l2": st.floats(0.05, 1.0), "l3": st.floats(0.05, 1.0), "a": st.floats(-0.5, 0.5),
    "b": st.floats(0.05, 0.5), "r": st.floats(0.02, 0.3), "m_p": st.floats(1.0, 100.0),
    "m3": st.floats(0.1, 5.0), "I3": st.floats(1e-4, 0.1), "I_w": st.floats(1e-4, 0.05),
})
states = st.tuples(hnp.arrays(float, 8, elements=st.floats(-np.pi, np.pi)),
                   hnp.arrays(float, 5, elements=st.floats(-3.0, 3.0)))


@functools.lru_cache(maxsize=64)
def robot_for(items):
    return mm.paper_robot(**dict(items))


@functools.lru_cache(maxsize=64)
def outputs_for(items):
    return mm.mazur_outputs(robot_for(items))


@pytest.mark.slow
@SETTINGS
@given(parameters, states)
def test_model_properties_for_any_parameters(params, state):
    robot = robot_for(tuple(sorted(params.items())))
    q, z = state
    d = robot.dynamics
    np.testing.assert_allclose(np.array(d.A(q)) @ np.array(d.G(q)), 0, atol=1e-12)
    Q = np.array(d.Q_star(q))
    np.testing.assert_allclose(Q, Q.T, atol=1e-12 * np.abs(Q).max())
    assert np.linalg.eigvalsh(Q).min() > 0
    h = 1e-6
    qdot = np.array(d.G(q)) @ z
    Q_dot = (np.array(d.Q_star(q + h * qdot)) - np.array(d.Q_star(q - h * qdot))) / (2 * h)
    C = np.array(d.C_star(q, z))
    S = Q_dot - 2 * C  # Property 2 of the package's own C*, no correction (measured ≤ 2.1e-8 rel.)
    rounding = np.finfo(float).eps * np.abs(Q).max() / h  # of the difference quotient, at any |z|
    np.testing.assert_allclose(S + S.T, 0, atol=1e-7 * max(1.0, np.abs(Q_dot).max()) + 4 * rounding)
    # C* z against Lagrange's equations of the hand-typed energy (measured ≤ 1.6e-9 rel. on random robots,
    # 1.0e-8 in hypothesis' corners: b = 0.06 m, m_p = 58 kg)
    reference = reduced_coriolis_vector(q, z, lambda x: np.array(d.G(x)), robot.params)
    np.testing.assert_allclose(C @ z, reference, rtol=0, atol=5e-8 * max(1.0, np.abs(reference).max()))


@pytest.mark.slow
@SETTINGS
@given(parameters, angle, angle, angle)
def test_determinants_are_the_papers_closed_forms(params, theta, theta1, theta3):
    items = tuple(sorted(params.items()))
    P = robot_for(items).params
    q = np.array([0.3, -0.2, theta, 0.0, 0.0, theta1, 0.1, theta3])
    det_m, det_r, _ = outputs_for(items).functions["margins"](q)
    reach = P.l2 + P.l3 * np.cos(theta3)
    np.testing.assert_allclose(float(det_m), -(2 / P.b) * (reach * np.cos(theta1) + P.a), atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(float(det_r), -P.l3 * np.sin(theta3) * reach, atol=1e-14, rtol=1e-12)


def test_c_parity_on_random_states(compiled):
    controller = compiled.controller

    @SETTINGS
    @given(states, hnp.arrays(float, (3, 5), elements=st.floats(-5.0, 5.0)))
    def check(state, desired):
        q, z = state
        det_m, det_r, _ = controller.outputs.functions["margins"](q)
        try:
            want = controller.torque(q, z, *desired)
        except mm.SingularConfigurationError as error:
            with pytest.raises(mm.SingularConfigurationError) as info:
                compiled.torque(q, z, *desired)
            assert info.value.condition == error.condition
            return
        got = compiled.torque(q, z, *desired)
        assert np.abs(got - want).max() <= 1e-10 * max(1.0, np.abs(want).max())
        margins = compiled.margins_batch(q[None, :], sigma_min=False)
        np.testing.assert_allclose([margins["det_Phi_m"][0], margins["det_Phi_r"][0]],
                                   [float(det_m), float(det_r)], rtol=1e-12, atol=1e-15)

    check()


junk = st.one_of(
    st.none(), st.text(max_size=5), st.booleans(), st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=2)), max_size=12),
    hnp.arrays(st.sampled_from([np.float64, np.float32, np.int64, np.complex128, np.bool_]),
               hnp.array_shapes(min_dims=0, max_dims=3, max_side=9)),
)


@pytest.mark.slow
def test_junk_into_the_ctypes_wrapper_raises_cleanly(compiled):
    scenario = mm.paper_scenario()
    good = [scenario.q0, scenario.z0, *scenario.trajectory(0.2)]

    @SETTINGS
    @given(st.integers(0, 4), junk)
    def single(position, value):
        args = list(good)
        args[position] = value
        try:
            u = compiled.torque(*args)
        except ValueError:  # includes SingularConfigurationError
            return
        assert u.shape == (5,) and np.all(np.isfinite(u))  # junk that happened to be valid

    @SETTINGS
    @given(st.integers(0, 4), junk, st.integers(0, 6))
    def batch(position, value, n):
        args = [np.tile(g, (n, 1)) for g in good]
        args[position] = value
        try:
            U = compiled.torque_batch(*args)
        except ValueError:
            return
        assert U.shape == (n, 5) and np.all(np.isfinite(U))

    single()
    batch()
