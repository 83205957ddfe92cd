"""Rotations as SX graphs: hat/vee, unit quaternions, Exp and Log of SO(3), smooth through the identity."""
from __future__ import annotations

import casadi as ca

__all__ = ["hat", "vee", "quaternion_to_matrix", "matrix_to_quaternion", "quaternion_log", "so3_exp",
           "so3_log", "so3_log_margin"]

_SERIES = 1e-4  # below this x² the atan(x)/x and sin(θ)/θ factors use their Taylor series


def hat(w) -> ca.SX:
    """``[w]×``: the skew matrix with ``[w]× a = w × a``."""
    w = ca.SX(w)
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def vee(S) -> ca.SX:
    """The vector of the skew part of ``S``: ``vee([w]×) = w``."""
    S = ca.SX(S)
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


def quaternion_to_matrix(quaternion) -> ca.SX:
    """Rotation matrix of a quaternion ``(w, x, y, z)``, normalised inside (any non-zero scale)."""
    q = ca.SX(quaternion)
    w, v = q[0], q[1:4]
    n2 = ca.dot(q, q)
    return ca.SX.eye(3) + (2 / n2) * (w * hat(v) + ca.mtimes(hat(v), hat(v)))


def matrix_to_quaternion(R) -> ca.SX:
    """Unit quaternion ``(w, x, y, z)`` with ``w ≥ 0`` of a rotation matrix (Shepperd's method:
    the branch of the largest of ``tr R``, ``R00``, ``R11``, ``R22``, accurate everywhere)."""
    R = ca.SX(R)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cands = []
    s = ca.sqrt(ca.fmax(1 + tr, 1e-300)) * 2
    cands.append(ca.vertcat(s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        s = ca.sqrt(ca.fmax(1 + R[i, i] - R[j, j] - R[k, k], 1e-300)) * 2
        q = [None] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
        cands.append(ca.vertcat(*q))
    keys = [tr, R[0, 0], R[1, 1], R[2, 2]]
    best = cands[3]
    for idx in (2, 1, 0):  # the first candidate whose key is the largest
        larger = ca.logic_and(ca.logic_and(keys[idx] >= keys[(idx + 1) % 4], keys[idx] >= keys[(idx + 2) % 4]),
                              keys[idx] >= keys[(idx + 3) % 4])
        best = ca.if_else(larger, cands[idx], best)
    return ca.if_else(best[0] < 0, -best, best)


def _atan_ratio(x2):
    """``atan(x)/x`` of ``x² = x2 ≥ 0``, smooth at 0 (series below ``_SERIES``)."""
    series = 1 - x2 / 3 + x2 ** 2 / 5 - x2 ** 3 / 7
    x = ca.sqrt(ca.fmax(x2, _SERIES))
    return ca.if_else(x2 < _SERIES, series, ca.atan(x) / x)


def quaternion_log(quaternion) -> ca.SX:
    """Rotation vector ``θ n`` [rad] of a unit quaternion ``(w, x, y, z)`` with ``w > 0`` (|θ| < π).

    ``θ n = 2 atan(|v|/w)/|v| · v``, smooth through the identity; singular as ``w → 0``
    (a half turn), where the rotation vector jumps from ``π n`` to ``−π n``.
    """
    q = ca.SX(quaternion)
    w, v = q[0], q[1:4]
    return 2 / w * _atan_ratio(ca.dot(v, v) / w ** 2) * v


def so3_exp(r) -> ca.SX:
    """``Exp(r) = I + (sin θ/θ)[r]× + ((1 − cos θ)/θ²)[r]×²`` of a rotation vector ``r`` [rad]
    (Rodrigues; any ``|r|``, smooth through 0)."""
    r = ca.SX(r)
    t2 = ca.dot(r, r)
    t = ca.sqrt(ca.fmax(t2, _SERIES))
    a = ca.if_else(t2 < _SERIES, 1 - t2 / 6 + t2 ** 2 / 120 - t2 ** 3 / 5040, ca.sin(t) / t)
    b = ca.if_else(t2 < _SERIES, 0.5 - t2 / 24 + t2 ** 2 / 720 - t2 ** 3 / 40320, (1 - ca.cos(t)) / t2)
    K = hat(r)
    return ca.SX.eye(3) + a * K + b * ca.mtimes(K, K)


def _trace_quaternion(R):
    """``(w, v)`` of the quaternion of ``R`` from its trace: ``w = √(1 + tr R)/2 = cos(θ/2)``,
    ``v = vee(R − Rᵀ)/(4w)``; exact while ``θ < π`` (``w > 0``)."""
    R = ca.SX(R)
    w = 0.5 * ca.sqrt(ca.fmax(1 + R[0, 0] + R[1, 1] + R[2, 2], 0))
    return w, vee(R) / (2 * w)


def so3_log(R) -> ca.SX:
    """``Log(R)``: the rotation vector of ``R`` [rad], for rotations by less than π.

    Smooth through the identity (where an output error lives); its derivative along
    ``Ṙ = R [ω]×`` is ``J_r(e)⁻¹ ω``. Undefined at a half turn: see :func:`so3_log_margin`.
    """
    w, v = _trace_quaternion(R)
    return 2 / w * _atan_ratio(ca.dot(v, v) / w ** 2) * v


def so3_log_margin(R) -> ca.SX:
    """``π − |Log(R)|`` [rad]: how far ``R`` is from a half turn, where ``Log`` is undefined."""
    w, v = _trace_quaternion(R)
    return 2 * ca.atan2(w, ca.norm_2(v))
