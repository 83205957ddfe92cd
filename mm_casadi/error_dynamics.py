"""Closed-form error dynamics of the tracking laws: poles, second- and third-order solutions, Hurwitz gains."""
from __future__ import annotations

import numpy as np

from .validation import as_gains

__all__ = ["OvershootWarning", "error_poles", "closed_form_error", "hurwitz_gains", "third_order_error",
           "polynomial_poles"]


class OvershootWarning(UserWarning):
    """Gains whose error dynamics have complex poles (``K_d² < 4 K_p``): the errors overshoot."""


def error_poles(Kp, Kd) -> np.ndarray:
    """Poles of ``ë + K_d ė + K_p e = 0`` per output, shape (ny, 2) complex [1/s]."""
    Kp, Kd = np.broadcast_arrays(np.atleast_1d(np.asarray(Kp, float)), np.atleast_1d(np.asarray(Kd, float)))
    with np.errstate(over="ignore", invalid="ignore"):
        root = np.sqrt((Kd**2 / 4 - Kp).astype(complex))
    return np.stack([-Kd / 2 + root, -Kd / 2 - root], axis=1)


def polynomial_poles(*coefficients) -> np.ndarray:
    """Poles of ``e⁽ⁿ⁾ + c_{n−1} e⁽ⁿ⁻¹⁾ + … + c_0 e = 0`` per output, shape (ny, n) complex [1/s].

    ``coefficients`` are ``c_0, …, c_{n−1}`` (each scalar or one per output); a non-finite
    coefficient gives non-finite poles (no exception).
    """
    cs = np.broadcast_arrays(*(np.atleast_1d(np.asarray(c, float)) for c in coefficients))
    out = np.full((cs[0].size, len(cs)), np.nan + 0j)
    for i, row in enumerate(zip(*cs)):
        if np.all(np.isfinite(row)):
            out[i] = np.roots([1.0, *row[::-1]])
    return out


def closed_form_error(e0, e_dot0, Kp, Kd, t) -> np.ndarray:
    """Solution of ``ë + K_d ė + K_p e = 0`` from ``e(0)``, ``ė(0)``, per output.

    Parameters
    ----------
    e0, e_dot0, Kp, Kd : array_like, shape (ny,)
        Initial errors, their rates and the gains (broadcast).
    t : array_like, shape (N,)
        Times since the start [s].

    Returns
    -------
    numpy.ndarray, shape (N, ny)
    """
    t = np.asarray(t, dtype=float)[:, None]
    e0, e_dot0, Kp, Kd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (e0, e_dot0, Kp, Kd)))
    alpha = -Kd / 2  # roots alpha ± beta
    disc = Kd**2 / 4 - Kp
    out = np.empty((t.shape[0], e0.size))
    for i in range(e0.size):
        a, d = alpha[i], disc[i]
        if abs(d) <= 1e-12 * Kd[i] ** 2:  # repeated root
            out[:, i] = (e0[i] + (e_dot0[i] - a * e0[i]) * t[:, 0]) * np.exp(a * t[:, 0])
        elif d > 0:
            s1, s2 = a + np.sqrt(d), a - np.sqrt(d)
            c1 = (e_dot0[i] - s2 * e0[i]) / (s1 - s2)
            out[:, i] = c1 * np.exp(s1 * t[:, 0]) + (e0[i] - c1) * np.exp(s2 * t[:, 0])
        else:
            w = np.sqrt(-d)
            out[:, i] = np.exp(a * t[:, 0]) * (e0[i] * np.cos(w * t[:, 0])
                                               + (e_dot0[i] - a * e0[i]) / w * np.sin(w * t[:, 0]))
    return out
def hurwitz_gains(K0, K1, K2, ny: int):
    """``(K0, K1, K2)`` as positive vectors of length ``ny`` with ``K2·K1 > K0`` per output:
    then ``s³ + K2 s² + K1 s + K0`` is Hurwitz (Routh–Hurwitz), and so is every error channel.

    Raises
    ------
    ValueError
        A gain that is not positive and finite, or an output with ``K2·K1 ≤ K0`` (named).
    """
    K0, K1, K2 = (as_gains(name, K, ny) for name, K in (("K0", K0), ("K1", K1), ("K2", K2)))
    bad = np.flatnonzero(K2 * K1 <= K0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"gains not Hurwitz for output {i}: need K2·K1 > K0, got K2·K1 = "
                         f"{K2[i] * K1[i]:.6g} <= K0 = {K0[i]:.6g}")
    return K0, K1, K2


def third_order_error(e0, e_dot0, e_ddot0, K0, K1, K2, t) -> np.ndarray:
    """Solution of ``e⃛ + K2 ë + K1 ė + K0 e = 0`` from ``e(0), ė(0), ë(0)``, per output.

    ``e(t) = Σ_k Σ_j c_kj t^j e^{s_k t}`` over the roots ``s_k`` of ``s³ + K2 s² + K1 s + K0``
    with their multiplicities (roots closer than 1e-4 of their scale are merged: a computed
    triple root scatters by ~1e-5, and merging keeps their accurate mean), ``c`` from
    the three initial conditions (a confluent Vandermonde system), real part taken.

    Parameters
    ----------
    e0, e_dot0, e_ddot0, K0, K1, K2 : array_like, shape (ny,)
        Initial errors and their first two rates; gains (broadcast).
    t : array_like, shape (N,)
        Times since the start [s].

    Returns
    -------
    numpy.ndarray, shape (N, ny)
    """
    t = np.asarray(t, dtype=float)
    args = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, float)) for a in (e0, e_dot0, e_ddot0, K0, K1, K2)))
    out = np.empty((t.size, args[0].size))
    for i, (a0, a1, a2, k0, k1, k2) in enumerate(zip(*args)):
        roots = np.roots([1.0, k2, k1, k0])
        scale = max(1.0, np.abs(roots).max())
        groups = []  # (root, multiplicity)
        for s in sorted(roots, key=lambda s: (s.real, s.imag)):
            if groups and abs(s - groups[-1][0]) <= 1e-4 * scale:
                root, mult = groups[-1]
                groups[-1] = ((root * mult + s) / (mult + 1), mult + 1)
            else:
                groups.append((s, 1))
        basis = [(s, j) for s, mult in groups for j in range(mult)]  # t^j e^{s t}
        # n-th derivative of t^j e^{st} at 0: n!/(n−j)! s^(n−j) for n >= j, else 0
        V = np.array([[0 if n < j else np.prod(range(n - j + 1, n + 1)) * s ** (n - j) for s, j in basis]
                      for n in range(3)], dtype=complex)
        c = np.linalg.solve(V, np.array([a0, a1, a2], dtype=complex))
        out[:, i] = sum(ck * t**j * np.exp(s * t) for ck, (s, j) in zip(c, basis)).real
    return out


