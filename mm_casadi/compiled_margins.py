"""Regularity margins of many states or configurations in one call of a compiled library."""
from __future__ import annotations

import numpy as np

from .c_api import STATUS
from .compiled_status import _ptr
from .validation import as_batch

__all__ = ["CompiledMargins"]


class CompiledMargins:
    """The margins of a compiled library (a part of :class:`~mm_casadi.compiled.CompiledController`:
    it needs the sizes, ``conditions``, the bound functions ``_f`` and :class:`StatusMapping`)."""


    def conditions_batch(self, X) -> np.ndarray:
        """The regularity margins (N, n_conditions) of N states ``X`` (N, nq + nz + n_state), as the law checks them."""
        X = as_batch("X", X, self.nq + self.nz + self.n_state)
        out = np.empty((X.shape[0], self.ncond))
        status = self._f["conditions_batch"](X.shape[0], _ptr(X), _ptr(out))
        if status != STATUS["OK"]:
            self._raise(status, (np.nan,) * self.ncond)
        return out

    def margins_batch(self, Q, sigma_min: bool = True, with_Phi: bool = False) -> dict:
        """Regularity margins of N configurations in one C call.

        Parameters
        ----------
        Q : array_like, shape (N, nq)
        sigma_min : bool
            Also σ_min(Φ), by a one-sided Jacobi SVD in C. Without it only the determinants
            are evaluated, from their cheapest graph (``<model>_dets``).
        with_Phi : bool
            Also return Φ itself.

        Returns
        -------
        dict
            ``det_Phi_m``, ``det_Phi_r``, one entry per regularity condition (at rest) (N,),
            and as asked ``sigma_min`` (N,), ``Phi`` (N, ny, ny).
        """
        given = Q
        Q = as_batch("Q", Q, self.nq, check_finite=False)  # C checks every row
        n = Q.shape[0]
        det_m, det_r = np.empty(n), np.empty(n)

        def failed(status):
            if status == STATUS["NONFINITE_INPUT"]:
                as_batch("Q", given, self.nq)  # raises, naming the row and column
            self._raise(status, (np.nan,) * self.ncond)
        conditions = np.empty((n, self.ncond))  # at rest, as OutputMap.margins
        status = self._f["conditions_at_rest_batch"](n, _ptr(Q), _ptr(conditions))
        if status != STATUS["OK"]:
            failed(status)
        named = {c: conditions[:, i] for i, c in enumerate(self.conditions)}
        if not (sigma_min or with_Phi):
            status = self._f["dets_batch"](n, _ptr(Q), _ptr(det_m), _ptr(det_r))
            if status != STATUS["OK"]:
                failed(status)
            return {"det_Phi_m": det_m, "det_Phi_r": det_r, **named}
        sigma = np.empty(n) if sigma_min else None
        Phi = np.empty((n, self.ny, self.ny)) if with_Phi else None
        status = self._f["margins_batch"](n, _ptr(Q), _ptr(det_m), _ptr(det_r),
                                          _ptr(sigma) if sigma_min else None,
                                          _ptr(Phi) if with_Phi else None)
        if status != STATUS["OK"]:
            failed(status)
        out = {"det_Phi_m": det_m, "det_Phi_r": det_r, **named}
        if sigma_min:
            out["sigma_min"] = sigma
        if with_Phi:
            out["Phi"] = Phi.transpose(0, 2, 1)  # C writes each Φ column-major
        return out
