"""Independent references for the tests: the RTR unicycle's kinetic energy typed body by body,
and the reduced Coriolis vector C*(q, z) z from it by finite differences (no CasADi graph of
the package enters either)."""
import numpy as np


def hand_kinetic_energy(q, qd, P):
    """Kinetic energy of the RTR unicycle typed from first principles, body by body."""
    x, y, th, phR, phL, t1, t2, t3 = q
    dx, dy, dth, dphR, dphL, dt1, dt2, dt3 = qd
    c, s = np.cos(th), np.sin(th)
    T = 0.5 * P.m_p * (dx**2 + dy**2) + 0.5 * P.I_p * dth**2
    for sign, dph in ((+1, dphR), (-1, dphL)):  # right wheel at y_p = -b
        vx, vy = dx + sign * P.b * c * dth, dy + sign * P.b * s * dth
        T += 0.5 * P.m_w * (vx**2 + vy**2) + 0.5 * P.I_w * dph**2 + 0.5 * P.I_wd * dth**2
    psi, dpsi = th + t1, dth + dt1
    vb = np.array([dx - P.a * s * dth, dy + P.a * c * dth])
    er, et = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    T += 0.5 * P.m1 * vb @ vb + 0.5 * P.I1 * dpsi**2
    v2 = vb + P.l2 / 2 * dpsi * et
    T += 0.5 * P.m2 * (v2 @ v2 + dt2**2) + 0.5 * P.I2 * dpsi**2
    rho, drho = P.l2 + P.l3 / 2 * np.cos(t3), -P.l3 / 2 * np.sin(t3) * dt3
    v3 = vb + drho * er + rho * dpsi * et
    dh3 = dt2 + P.l3 / 2 * np.cos(t3) * dt3
    T += 0.5 * P.m3 * (v3 @ v3 + dh3**2) + 0.5 * P.I3 * (dpsi**2 * np.cos(t3) ** 2 + dt3**2)
    return T


def hand_inertia(q, P):
    """``M(q)`` of :func:`hand_kinetic_energy` by polarisation (exact for a quadratic form)."""
    n = len(q)
    E = np.eye(n)
    T = [hand_kinetic_energy(q, E[i], P) for i in range(n)]
    return np.array([[hand_kinetic_energy(q, E[i] + E[j], P) - T[i] - T[j] if i != j else 2 * T[i]
                      for j in range(n)] for i in range(n)])


def directional_derivative(f, q, v, h=1e-3):
    """``d/ds f(q + s v)`` at ``s = 0`` by the fourth-order central difference with steps of
    ``h`` along ``v/|v|`` in q (truncation O(h⁴), rounding O(eps/h): about 1e-11 relative)."""
    norm = np.linalg.norm(v)
    if norm == 0:
        return np.zeros_like(f(q))
    u = v / norm
    at = lambda s: f(q + s * h * u)  # noqa: E731
    return norm * (8 * (at(1) - at(-1)) - (at(2) - at(-2))) / (12 * h)


def reduced_coriolis_vector(q, z, G, P):
    """``C*(q, z) z = G_fᵀ (Ṁ q̇ − ∂T/∂q + M Ġ_f z)`` at ``q̇ = G_f z``: the velocity terms of
    Lagrange's equations projected on the admissible motions, every derivative a central
    difference of the hand-typed energy (:func:`directional_derivative`); ``G(q)`` is the
    kinematics ``q̇ = G_f z``."""
    Gq = G(q)
    qdot = Gq @ z
    M = hand_inertia(q, P)
    M_dot = directional_derivative(lambda x: hand_inertia(x, P), q, qdot)
    E = np.eye(len(q))
    dT_dq = np.array([directional_derivative(lambda x: hand_kinetic_energy(x, qdot, P), q, E[k])
                      for k in range(len(q))])
    G_dot = directional_derivative(G, q, qdot)
    return Gq.T @ (M_dot @ qdot - dT_dq + M @ G_dot @ z)
