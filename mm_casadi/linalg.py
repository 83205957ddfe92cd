"""Square SX solves for the blocks of Φ and B*: cofactors up to 3×3, one pivoted LU above."""
from __future__ import annotations

import casadi as ca

__all__ = ["solve_block", "lu_solve"]


def _adjugate(A: ca.SX):
    """``(adj A, det A)`` of a small square SX matrix by cofactors; above 3×3 ``adj`` is None and
    ``det A`` the product of the pivots of :func:`lu_solve`."""
    n = A.shape[0]
    if n == 1:
        return ca.SX.ones(1, 1), A[0, 0]
    if n == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        return ca.vertcat(ca.horzcat(A[1, 1], -A[0, 1]), ca.horzcat(-A[1, 0], A[0, 0])), det
    if n == 3:
        c0, c1, c2 = A[:, 0], A[:, 1], A[:, 2]
        adj = ca.horzcat(ca.cross(c1, c2), ca.cross(c2, c0), ca.cross(c0, c1)).T
        return adj, ca.dot(c0, ca.cross(c1, c2))
    return None, lu_solve(A, ca.SX.zeros(n))[1]


def solve_block(A: ca.SX, b: ca.SX):
    """Solve ``A x = b`` for a square SX block of Φ; returns ``(x, det A)``.

    Up to 3×3 by cofactors (cheaper than any symbolic factorisation, and the determinant is the
    regularity margin we report anyway); larger blocks by one LU with partial pivoting whose
    pivots give the determinant (:func:`lu_solve`: a symbolic QR grows
    faster, and cofactor determinants about 2.4× per size).
    """
    if A.shape[0] > 3:
            return lu_solve(A, b)
    adj, det = _adjugate(A)
    return ca.mtimes(adj, b) / det, det


# --- the solve ---------------------------------------------------------------------------------

def _unit_row(row) -> int | None:
    """Column of the only structurally non-zero entry of ``row`` when that entry is a constant."""
    nz = [j for j, x in enumerate(row) if not x.is_zero()]
    return nz[0] if len(nz) == 1 and row[nz[0]].is_constant() else None


def lu_solve(A: ca.SX, b: ca.SX):
    """``(A⁻¹ b, det A)`` for a square SX matrix, by Gaussian elimination with pivoting.

    Rows with a single constant entry (the rows of joint-coordinate outputs) are eliminated
    first and exactly (a static choice: they need no division and no search). The rest is
    Gaussian elimination where, at every column, each structurally non-zero candidate row whose
    entry is larger in magnitude than the pivot's is *added* to the pivot row, with the sign
    that makes the magnitudes add (``top + copysign(s, top·other) · other``, ``s ∈ {0, 1}`` from
    one comparison; a symbolic graph has no runtime branches). The pivot then ends at least as
    large as every candidate, so every multiplier is at most 1 in magnitude as with LAPACK's
    partial pivoting (``getrf``), at every state; a row addition leaves the determinant
    unchanged, and costs two operations per entry where a conditional swap of two rows costs
    six. The determinant is the product of the pivots (with the sign of the static swaps).
    """
    n = A.shape[0]
    rows = [[A[i, j] for j in range(n)] for i in range(n)]
    rhs = [b[i] for i in range(n)]
    live_r, live_c = list(range(n)), list(range(n))
    x = [None] * n
    det, sign = ca.SX(1), 1
    changed = True
    while changed:  # exact unit rows: x_j = b_i / c, removed from the others
        changed = False
        for pi, i in enumerate(live_r):
            j = _unit_row([rows[i][c] for c in live_c])
            if j is None:
                continue
            col = live_c[j]
            c = rows[i][col]
            x[col] = rhs[i] / c
            det = det * c
            sign *= -1 if (pi + j) % 2 else 1
            live_r.pop(pi)
            live_c.pop(j)
            for r in live_r:
                if not rows[r][col].is_zero():
                    rhs[r] = rhs[r] - rows[r][col] * x[col]
            changed = True
            break
    k = len(live_r)
    M = [[rows[i][c] for c in live_c] + [rhs[i]] for i in live_r]
    for col in range(k):
        candidates = [r for r in range(col, k) if not M[r][col].is_zero()]
        if not candidates:
            return ca.SX.nan(n, 1), ca.SX(0)  # structurally singular
        first = candidates[0]
        if first != col:  # a static swap brings a structurally non-zero candidate up
            M[col], M[first] = M[first], M[col]
            sign = -sign
            candidates = [col if r == first else r for r in candidates]
        for r in candidates[1:]:  # add a larger candidate to the pivot row, magnitudes adding
            top, other = M[col][col], M[r][col]
            s = ca.copysign(ca.fabs(top) < ca.fabs(other), top * other)
            for c in range(col, k + 1):
                if not M[r][c].is_zero():
                    M[col][c] = M[col][c] + s * M[r][c]
        pivot = M[col][col]
        det = det * pivot
        inv = 1 / pivot
        for r in range(col + 1, k):
            if M[r][col].is_zero():
                continue
            factor = M[r][col] * inv
            for c in range(col + 1, k + 1):
                if not M[col][c].is_zero():
                    M[r][c] = M[r][c] - factor * M[col][c]
    sol = [None] * k
    for r in reversed(range(k)):
        acc = M[r][k]
        for c in range(r + 1, k):
            if not M[r][c].is_zero():
                acc = acc - M[r][c] * sol[c]
        sol[r] = acc / M[r][r]
    for j, col in enumerate(live_c):
        x[col] = sol[j]
    return ca.vertcat(*x), sign * det
