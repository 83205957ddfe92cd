"""Recursive SX graphs of a serial arm on any platform: Newton–Euler inverse dynamics, Φ, Φ̇ z, pivoted LU.

The Lagrangian route (:mod:`mm_casadi.model`) differentiates the kinetic energy of the whole robot:
its inverse dynamics, ``Φ = ∂y/∂q G_f`` and ``Φ̇ z`` grow like n² (and worse) in the number of arm
joints. Here the arm is walked once, base to tip, and back (Featherstone's RNEA in the classical
Luh–Walker–Paul form, one 3-vector recursion per link), so every part grows like n:

- :func:`inverse_dynamics` ``τ(q, q̇, q̈)`` of the whole unconstrained tree with gravity, in the
  package's coordinates (world ``x, y, θ`` first): the arm by Newton–Euler on a moving base (the
  platform frame, whose pose is a nonlinear function of ``q_m``: its velocity and acceleration come
  from that map's Jacobian and its time derivative), the platform's own bodies (chassis, wheel
  spins, steering knuckles, whatever their placement) by the Lagrangian of their few coordinates;
- :class:`ArmKinematics`: link frames, geometric Jacobians and the accelerations at ``q̈_r = 0``
  relative to the platform, from which :func:`output_kinematics` builds ``y``, ``Φ`` and the drift
  ``Φ̇ z`` (one acceleration pass at ``q̈ = Ġ_f z``) of points, frame axes (tool yaw and pitch) and
  joint coordinates — outputs in the world compose the platform's pose with these;
- :func:`lu_solve`: one LU per block with partial pivoting by ``if_else`` (exact unit rows of joint
  outputs eliminated first), whose pivots give the block's determinant;
- :func:`mass_matrix`: the projected inertia ``Q* = G_fᵀ M G_f`` by composite rigid bodies
  (Walker–Orin's third method, the CRBA).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from .bodies import _body_angular_velocity, _element, kinetic_energy, potential_energy, rot_axis, rotation_matrix
from .linalg import lu_solve  # noqa: F401  (its home is linalg; kept here for the route's readers)

__all__ = ["ArmKinematics", "inverse_dynamics", "mass_matrix", "supports", "PartKinematics"]


def supports(arm) -> bool:
    """Whether the recursive route can walk ``arm``: a :class:`~mm_casadi.arms.SerialArm`, with
    or without payloads (:class:`~mm_casadi.runtime.PayloadArm`); masses may be symbols."""
    from .arms.serial import SerialArm
    return isinstance(_unwrapped(arm)[0], SerialArm)


def _unwrapped(arm):
    """``(the chain, [(mass, position in the tool frame) of each payload it carries]``): an arm
    carrying a payload (:class:`~mm_casadi.runtime.PayloadArm`, not imported here: the runtime
    builds models) holds the carried arm, the mass and the position as its fields."""
    payloads = []
    while {"arm", "mass", "position"} <= set(getattr(arm, "__dict__", ())):
        payloads.append((arm.mass, arm.position))
        arm = arm.arm
    return arm, payloads


def _numeric(value) -> bool:
    """True for numbers and arrays of them (DM included); False for anything holding a symbol."""
    if isinstance(value, (tuple, list)):
        return all(_numeric(v) for v in value)
    return not (isinstance(value, ca.SX) and not value.is_constant())


def _clean(matrix) -> ca.DM:
    """A constant matrix with round-off folded to exact 0 and ±1 (``cos(π/2)`` = 6e-17 would
    otherwise keep a product alive in every graph that it multiplies)."""
    a = np.array(matrix, dtype=float)
    a[np.abs(a) < 1e-14] = 0.0
    a[np.abs(a - 1) < 1e-14] = 1.0
    a[np.abs(a + 1) < 1e-14] = -1.0
    return ca.DM(a)


def _joint_rotation(axis: np.ndarray, angle) -> ca.SX:
    """Rotation by ``angle`` about a constant unit ``axis``: elementary when it can be."""
    for i, name in enumerate("xyz"):
        if abs(abs(axis[i]) - 1.0) < 1e-12:
            return _element(name, angle if axis[i] > 0 else -angle)[0]
    return rot_axis(axis, angle)


@dataclass(frozen=True, eq=False)
class _Link:
    """One joint and its link with constants cleaned: ``T_i = T_{i−1} · (xyz, R0) · motion(q_i + offset)``."""

    xyz: ca.DM
    R0: ca.DM
    axis: np.ndarray
    e: ca.DM
    revolute: bool
    mass: float
    com: ca.DM
    inertia: ca.DM
    offset: float = 0.0

    def relative(self, q_i):
        """``(p, R)``: the link frame's origin and rotation in its parent's frame."""
        if self.revolute:
            angle = q_i + self.offset if self.offset else q_i
            return self.xyz, ca.mtimes(self.R0, _joint_rotation(self.axis, angle))
        return self.xyz + ca.mtimes(self.R0, self.e) * q_i, ca.SX(self.R0)


def _nonzeros(a: np.ndarray) -> int:
    return int(np.sum(np.abs(a) > 1e-14))


def _sparsest_offset(R0: np.ndarray, axis: np.ndarray):
    """``(R0 Rot(axis, −φ), φ)`` with the fewest non-zero entries: ``R0 Rot(axis, q)`` is the same
    rotation as ``R0 Rot(axis, −φ) · Rot(axis, q + φ)``, and a DH row's ``Rx(α) Rz(θ0)`` becomes
    ``Rx(α)`` (entries 0, ±1) times a rotation by ``q + θ0``: one addition instead of a dense product
    in every recursion that the link enters."""
    k = next((i for i in range(3) if abs(abs(axis[i]) - 1.0) < 1e-12), None)
    if k is None:
        return R0, 0.0
    a, b = [i for i in range(3) if i != k]
    candidates = {0.0}
    for row in R0:  # angles that zero one entry of a row in the plane of the rotation
        for base in (np.arctan2(row[b], row[a]), np.arctan2(row[a], row[b])):
            candidates.update(s * base + j * np.pi / 2 for s in (1, -1) for j in range(4))
    best = (_nonzeros(R0), 0.0, R0)
    for phi in sorted(candidates, key=abs):
        phi = float(np.arctan2(np.sin(phi), np.cos(phi)))
        M = R0 @ np.asarray(ca.DM(_joint_rotation(axis, ca.DM(-phi))), float)
        if _nonzeros(M) < best[0]:
            best = (_nonzeros(M), phi, M)
    return best[2], best[1]


def _links(arm) -> list:
    """The arm's links with their declared masses (``with_parameters``: numbers or symbols), a
    payload merged into the last link's inertial."""
    arm, payloads = _unwrapped(arm)
    links, masses = [], dict(getattr(arm, "masses", ()))  # declared masses (with_parameters) win
    for j in arm.joints:
        I = j.inertial
        R0, offset = np.asarray(j.origin_R, float), 0.0
        if j.type == "revolute":
            R0, offset = _sparsest_offset(R0, np.asarray(j.axis, float))
        links.append(_Link(_clean(j.origin_xyz), _clean(R0), np.asarray(j.axis, float), _clean(j.axis),
                           j.type == "revolute", masses.get(j.link, I.mass), _clean(I.com), _clean(I.inertia),
                           offset))
    for mass, position in payloads:
        if _numeric(mass) and float(mass) == 0:
            continue  # no payload: no term in any graph
        at = ca.DM(arm.tool_xyz) + ca.mtimes(ca.DM(arm.tool_R), ca.vertcat(*position))  # in the last link's frame
        links[-1] = _with_point_mass(links[-1], mass, at)
    return links


def _with_point_mass(link, m_p, c_p):
    """``link`` with a point mass ``m_p`` at ``c_p`` (link axes) merged into its inertial: total
    mass ``M``, mass centre ``c' = (m c + m_p c_p) / M``, inertia about it ``I_c + m S(c − c') +
    m_p S(c_p − c')`` with ``S(r) = |r|² E − r rᵀ`` (numbers stay numbers)."""
    m, c, I = link.mass, link.com, link.inertia
    if _numeric((m, m_p, c_p)):
        m, m_p = float(m), float(m_p)
        c, c_p, I = (np.asarray(x, float) for x in (c, c_p, I))
        M = m + m_p
        cm = (m * c.ravel() + m_p * c_p.ravel()) / M
        S = lambda r: r @ r * np.eye(3) - np.outer(r, r)  # noqa: E731
        return replace(link, mass=M, com=_clean(cm), inertia=_clean(I + m * S(c.ravel() - cm) + m_p * S(c_p.ravel() - cm)))
    c, c_p = ca.SX(c), ca.SX(c_p)
    M = m + m_p
    cm = (m * c + m_p * c_p) / M
    S = lambda r: ca.dot(r, r) * ca.SX.eye(3) - ca.mtimes(r, r.T)  # noqa: E731
    return replace(link, mass=M, com=cm, inertia=ca.SX(I) + m * S(c - cm) + m_p * S(c_p - cm))


def _base_inertial(arm):
    from .arms.serial import Inertial
    return sum((i for _, i in getattr(arm, "fixed", ())), Inertial())


def _cross(a, b):
    return ca.cross(ca.SX(a), ca.SX(b))


# --- inverse dynamics -------------------------------------------------------------------------

def _platform_frame_motion(platform, q, qdot, qddot, mount_xyz, mount_R, gravity):
    """Velocity and acceleration of the arm's base frame in its own axes, from the platform frame's
    pose ``(o(q_m), R_p(q_m))`` by its Jacobian and that Jacobian's time derivative.

    Returns ``(v0, ω0, a0, ω̇0)`` with ``a0`` the base origin's acceleration plus ``g e_z`` (so
    that gravity rides along the recursion as an upward acceleration of the base).
    """
    n = len(platform.coordinate_names)
    q_m = q[:n]
    origin, chain = platform.frame(q_m)
    R_p = rotation_matrix(chain)
    omega_p = _body_angular_velocity(chain, None, q, qdot)  # None: no inertia, so no shortcut
    alpha_p = ca.jtimes(omega_p, q, qdot) + ca.jtimes(omega_p, qdot, qddot)
    v_o = ca.jtimes(origin, q, qdot)
    a_o = ca.jtimes(v_o, q, qdot) + ca.jtimes(origin, q, qddot)
    v_p = ca.mtimes(R_p.T, v_o)
    a_p = ca.mtimes(R_p.T, a_o + ca.DM([0, 0, gravity]))
    m = mount_xyz
    Rm = mount_R.T
    omega0 = ca.mtimes(Rm, omega_p)
    alpha0 = ca.mtimes(Rm, alpha_p)
    v0 = ca.mtimes(Rm, v_p + _cross(omega_p, m))
    a0 = ca.mtimes(Rm, a_p + _cross(alpha_p, m) + _cross(omega_p, _cross(omega_p, m)))
    return v0, omega0, a0, alpha0


def _newton_euler(links, base_inertial, q_r, qd_r, qdd_r, omega0, alpha0, a0):
    """Luh–Walker–Paul recursion in link axes: joint forces ``τ_r`` and the wrench ``(f0, n0)``
    the arm needs at its base frame (in base axes), given the base's motion (gravity in ``a0``)."""
    forces, torques, rel = [], [], []
    omega, alpha, a = omega0, alpha0, a0
    for i, link in enumerate(links):
        p, R = link.relative(q_r[i])
        Rt = R.T
        a = ca.mtimes(Rt, a + _cross(alpha, p) + _cross(omega, _cross(omega, p)))
        if link.revolute:
            w = ca.mtimes(Rt, omega)
            omega = w + link.e * qd_r[i]
            alpha = ca.mtimes(Rt, alpha) + _cross(w, link.e * qd_r[i]) + link.e * qdd_r[i]
        else:
            omega, alpha = ca.mtimes(Rt, omega), ca.mtimes(Rt, alpha)
            a = a + 2 * _cross(omega, link.e * qd_r[i]) + link.e * qdd_r[i]
        a_c = a + _cross(alpha, link.com) + _cross(omega, _cross(omega, link.com))
        forces.append(link.mass * a_c)
        torques.append(ca.mtimes(link.inertia, alpha) + _cross(omega, ca.mtimes(link.inertia, omega)))
        rel.append((p, R))
    tau = [None] * len(links)
    f, nt = ca.SX.zeros(3), ca.SX.zeros(3)
    for i in reversed(range(len(links))):
        link = links[i]
        if i + 1 < len(links):
            p_next, R_next = rel[i + 1]
            f_child = ca.mtimes(R_next, f)
            nt = ca.mtimes(R_next, nt) + _cross(p_next, f_child)
            f = f_child
        nt = nt + torques[i] + _cross(link.com, forces[i])
        f = f + forces[i]
        tau[i] = ca.dot(link.e, nt) if link.revolute else ca.dot(link.e, f)
    p1, R1 = rel[0]
    f0 = ca.mtimes(R1, f)
    n0 = ca.mtimes(R1, nt) + _cross(p1, f0)
    if base_inertial.mass or np.any(base_inertial.inertia):  # the arm's fixed base link
        c, I = _clean(base_inertial.com), _clean(base_inertial.inertia)
        F = base_inertial.mass * (a0 + _cross(alpha0, c) + _cross(omega0, _cross(omega0, c)))
        f0 = f0 + F
        n0 = n0 + ca.mtimes(I, alpha0) + _cross(omega0, ca.mtimes(I, omega0)) + _cross(c, F)
    return ca.vertcat(*tau), f0, n0


def inverse_dynamics(platform, arm, gravity: float, q: ca.SX, qdot, qddot) -> ca.SX:
    """Generalised forces ``τ = M(q) q̈ + C(q, q̇) q̇ + D(q)`` of the unconstrained robot [N, N m].

    The arm by Newton–Euler on the moving platform frame, its base wrench mapped to ``q_m`` by the
    transpose of the base frame's Jacobian; the platform's own bodies by their Lagrangian (a graph
    of the few platform coordinates, constant in the number of arm joints).
    """
    n = len(platform.coordinate_names)
    q_m = q[:n]
    given = (qdot, qddot)
    qdot, qddot = ca.SX.sym("qdot", q.numel()), ca.SX.sym("qddot", q.numel())  # AD needs symbols
    bodies = platform.bodies(q_m)
    T = kinetic_energy(bodies, q, qdot)
    dT = ca.gradient(T, qdot)
    tau = (ca.jtimes(dT, q, qdot) + ca.jtimes(dT, qdot, qddot) - ca.gradient(T, q)
           + ca.gradient(potential_energy(bodies, gravity), q))
    v0, omega0, a0, alpha0 = _platform_frame_motion(platform, q, qdot, qddot, _clean(arm.mount_xyz),
                                                    _clean(arm.mount_R), gravity)
    tau_r, f0, n0 = _newton_euler(_links(arm), _base_inertial(arm), q[n:], qdot[n:], qddot[n:],
                                  omega0, alpha0, a0)
    # power of the base wrench, f0·v0 + n0·ω0, is linear in q̇_m: its gradient is J_0ᵀ (f0, n0)
    f_s, n_s = ca.SX.sym("f0", 3), ca.SX.sym("n0", 3)
    tau_m = ca.gradient(ca.dot(f_s, v0) + ca.dot(n_s, omega0), qdot)[:n]
    tau_m = ca.substitute(tau_m, ca.vertcat(f_s, n_s), ca.vertcat(f0, n0))
    return ca.substitute(tau + ca.vertcat(tau_m, tau_r), ca.vertcat(qdot, qddot), ca.densify(ca.vertcat(*given)))


def _symmetric(entry) -> ca.SX:
    """The symmetric 3×3 SX whose upper entries are ``entry(a, b)``, ``a ≤ b`` (each built once:
    CSE does not see that ``X[0, 1]`` and ``X[1, 0]`` of a product are the same number)."""
    S = ca.SX.zeros(3, 3)
    for a in range(3):
        for b in range(a, 3):
            S[a, b] = S[b, a] = entry(a, b)
    return S


def _spatial(mass, com, inertia):
    """``(m, h, I_O)`` of a body about its frame's origin, in its axes: mass, first moment
    ``h = m c`` and ``I_O = I_c + m (|c|² E − c cᵀ)`` (numbers, or SX where a mass is a symbol)."""
    if _numeric((mass, com, inertia)):
        mass, c = float(mass), np.asarray(com, float).ravel()
        I = np.asarray(inertia, float) + mass * (c @ c * np.eye(3) - np.outer(c, c))
        return mass, _clean(mass * c), _clean(I)
    c = ca.SX(com)
    return mass, mass * c, ca.SX(inertia) + mass * (ca.dot(c, c) * ca.SX.eye(3) - ca.mtimes(c, c.T))


def _moved(body, p, R):
    """``(m, h, I_O)`` of a body given in a child frame, in its parent's axes about the parent's
    origin, the child posed at ``(p, R)``: ``h' = R h + m p``, ``I' = R I Rᵀ + m(|p|² E − p pᵀ)
    + 2 (h_R·p) E − p h_Rᵀ − h_R pᵀ`` with ``h_R = R h``."""
    m, h, I = body
    p, R = ca.SX(p), ca.SX(R)
    h_R = ca.mtimes(R, h)
    RI = ca.mtimes(R, I)
    hp, pp = ca.dot(h_R, p), ca.dot(p, p)

    def entry(a, b):
        e = ca.dot(RI[a, :].T, R[b, :].T) - m * p[a] * p[b] - p[a] * h_R[b] - h_R[a] * p[b]
        return e + m * pp + 2 * hp if a == b else e
    return m, h_R + m * p, _symmetric(entry)


def _added(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def _momentum(body, v, omega):
    """Linear and angular momentum (about the origin) of ``body`` = ``(m, h, I_O)`` moving with
    origin velocity ``v`` and angular velocity ``omega``: ``(m v + ω × h, I_O ω + h × v)``."""
    m, h, I = body
    return m * v + _cross(omega, h), ca.mtimes(I, omega) + _cross(h, v)


def mass_matrix(platform, arm, q: ca.SX, G_f: ca.SX) -> ca.SX:
    """``Q* = G_fᵀ M G_f`` by the composite-rigid-body algorithm (Walker–Orin's method 3).

    The composite inertia of links ``i…`` in link ``i``'s axes (one move per link, tip to base);
    column ``i``'s force, the composite's momentum for a unit rate of joint ``i``, carried down
    the chain: row ``j < i`` is joint ``j``'s component of it, the platform's rows its power
    along the base frame's motion per auxiliary velocity ``B_0 = J_0 G`` (6 × m). The platform's
    own bodies (chassis, wheels) by the Hessian of their kinetic energy in ``z``.
    """
    n = len(platform.coordinate_names)
    nq, nz = G_f.shape
    m = nz - (nq - n)
    q_r = q[n:]
    links = _links(arm)
    p = len(links)
    rel = [link.relative(q_r[i]) for i, link in enumerate(links)]
    composite = [None] * p
    for i in reversed(range(p)):
        own = _spatial(links[i].mass, links[i].com, links[i].inertia)
        composite[i] = own if i + 1 == p else _added(own, _moved(composite[i + 1], *rel[i + 1]))
    Q = ca.SX.zeros(nz, nz)
    base_forces = []
    for i, link in enumerate(links):
        mass, h, I = composite[i]
        e = link.e
        f, nt = (_cross(e, h), ca.mtimes(I, e)) if link.revolute else (mass * e, _cross(h, e))
        Q[m + i, m + i] = ca.dot(e, nt) if link.revolute else ca.dot(e, f)
        for j in reversed(range(-1, i)):  # carried to frame j (−1: the arm's base frame)
            p_j, R_j = rel[j + 1]
            f = ca.mtimes(R_j, f)
            nt = ca.mtimes(R_j, nt) + _cross(p_j, f)
            if j >= 0:
                e_j = links[j].e
                Q[m + i, m + j] = Q[m + j, m + i] = ca.dot(e_j, nt) if links[j].revolute else ca.dot(e_j, f)
        base_forces.append((f, nt))
    fixed = _base_inertial(arm)  # the arm's fixed base links, in the base frame
    base = _added(_moved(composite[0], *rel[0]), _spatial(fixed.mass, fixed.com, fixed.inertia))
    qdot = ca.SX.sym("qdot", nq)
    v0, omega0, _, _ = _platform_frame_motion(platform, q, qdot, ca.SX.zeros(nq), _clean(arm.mount_xyz),
                                              _clean(arm.mount_R), 0.0)
    B0 = ca.mtimes(ca.jacobian(ca.vertcat(v0, omega0), qdot)[:, :n], G_f[:n, :m])
    columns = [(B0[:3, k], B0[3:, k]) for k in range(m)]
    for k, (v_k, w_k) in enumerate(columns):
        for i, (f, nt) in enumerate(base_forces):
            Q[k, m + i] = Q[m + i, k] = ca.dot(v_k, f) + ca.dot(w_k, nt)
        P_k, L_k = _momentum(base, v_k, w_k)
        for j in range(k + 1):
            Q[j, k] = Q[k, j] = ca.dot(columns[j][0], P_k) + ca.dot(columns[j][1], L_k)
    z = ca.SX.sym("z", nz)
    T = kinetic_energy(platform.bodies(q[:n]), q, qdot)
    Q_bodies = ca.hessian(ca.substitute(T, qdot, ca.mtimes(G_f, z)), z)[0]
    return Q + ca.substitute(Q_bodies, z, ca.SX.zeros(nz))


# --- kinematics of the outputs -----------------------------------------------------------------

class ArmKinematics:
    """Link frames of a serial arm in the platform frame, with the motion relative to the platform.

    For link ``i``: origin ``o[i]``, rotation ``R[i]``, joint axis ``z[i]`` (platform axes), and,
    along ``q̇_r`` with ``q̈_r = 0``, the angular velocity ``omega[i]``, angular acceleration
    ``alpha[i]`` and the origin's acceleration ``acc[i]``. Frame ``-1`` is the arm's base.
    """

    def __init__(self, arm, q_r: ca.SX, qd_r: ca.SX):
        self.arm, self.q_r, self.qd_r = arm, q_r, qd_r
        self.links = _links(arm)
        self.revolute = [lk.revolute for lk in self.links]
        o, R = _clean(arm.mount_xyz), ca.SX(_clean(arm.mount_R))
        self.base = (ca.SX(o), R)
        omega, alpha, acc = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3)
        self.o, self.R, self.z, self.omega, self.alpha, self.acc = [], [], [], [], [], []
        for i, link in enumerate(self.links):
            p, R_rel = link.relative(q_r[i])
            r = ca.mtimes(R, p)
            R = ca.mtimes(R, R_rel)
            z = ca.mtimes(R, link.e)
            acc = acc + _cross(alpha, r) + _cross(omega, _cross(omega, r))
            if link.revolute:
                w = z * qd_r[i]
                alpha = alpha + _cross(omega, w)
                omega = omega + w
            else:
                acc = acc + 2 * _cross(omega, z * qd_r[i])
            o = o + r
            for store, value in ((self.o, o), (self.R, R), (self.z, z), (self.omega, omega),
                                 (self.alpha, alpha), (self.acc, acc)):
                store.append(value)
        self.names = {"base": -1}
        self.names.update({j.link: i for i, j in enumerate(arm.joints)})
        tool = len(self.links) - 1
        self.tool = (self.o[tool] + ca.mtimes(self.R[tool], _clean(arm.tool_xyz)),
                     ca.mtimes(self.R[tool], _clean(arm.tool_R)))

    def frame(self, name: str):
        """``(link index, origin, R)`` of a named frame (``"base"``, a link, ``"tool"``)."""
        if name == "tool":
            return len(self.links) - 1, *self.tool
        i = self.names[name]
        return (i, *self.base) if i < 0 else (i, self.o[i], self.R[i])

    def point(self, link: int, p: ca.SX):
        """``(J, a)`` of a point ``p`` (platform axes) fixed to ``link``: ``ṗ = J q̇_r``, ``p̈`` at ``q̈_r = 0``."""
        cols = []
        for k in range(len(self.links)):
            if k > link:
                cols.append(ca.SX.zeros(3))
            elif self.revolute[k]:
                cols.append(_cross(self.z[k], p - self.o[k]))
            else:
                cols.append(self.z[k])
        if link < 0:
            return ca.horzcat(*cols), ca.SX.zeros(3)
        r = p - self.o[link]
        w = self.omega[link]
        return ca.horzcat(*cols), self.acc[link] + _cross(self.alpha[link], r) + _cross(w, _cross(w, r))

    def direction(self, link: int, u: ca.SX):
        """``(J, a)`` of a unit vector ``u`` fixed to ``link``: ``u̇ = J q̇_r``, ``ü`` at ``q̈_r = 0``."""
        cols = [_cross(self.z[k], u) if (k <= link and self.revolute[k]) else ca.SX.zeros(3)
                for k in range(len(self.links))]
        if link < 0:
            return ca.horzcat(*cols), ca.SX.zeros(3)
        w = self.omega[link]
        return ca.horzcat(*cols), _cross(self.alpha[link], u) + _cross(w, _cross(w, u))


@dataclass(frozen=True, eq=False)
class PartKinematics:
    """One output part as ``y = F(q_m, w)`` of a local quantity ``w(q_r)`` with ``ẇ = J_w q̇_r`` and
    ``ẅ`` at ``q̈_r = 0`` (``w_sym`` is the symbol ``F`` is written in); ``margin``: the part's
    representation margin in the same symbols (angles of a frame's axis), or None."""

    F: ca.SX
    w_sym: ca.SX
    w: ca.SX
    J_w: ca.SX
    a_w: ca.SX
    margin: ca.SX | None = None
