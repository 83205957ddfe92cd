"""The C API's status codes as typed Python errors, worded from the library's manifest."""
from __future__ import annotations

import ctypes

import numpy as np

from .c_api import STATUS, status_name
from .errors import LibraryError, NonFiniteResultError, SingularConfigurationError

__all__ = ["StatusMapping"]


def _ptr(array: np.ndarray):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class StatusMapping:
    """Turns a status of a compiled library into the error Python raises for it (a part of
    :class:`~mm_casadi.compiled.CompiledController`: it needs ``name``, ``interface``,
    ``parameters``, ``conditions``, ``p`` and the bound functions ``_f``)."""


    def _parameter_error(self, p, where: str = "") -> ValueError:
        try:
            self.parameters.check(p)
        except ValueError as exc:
            return ValueError(f"{self.name}: {exc}{where}")
        return ValueError(f"{self.name}: the C API refused the parameters{where}")

    def _singular_error(self, index: int, value: float, threshold: float, time=None) -> SingularConfigurationError:
        """The error of condition ``index`` (worded as the controller's, from the manifest)."""
        margins = self.interface["signals"]["margins"]
        return SingularConfigurationError(self.conditions[index], float(value), float(threshold), time, self.name,
                                          margins["meanings"][index], margins["units"][index])

    def _singular(self, status: int, margins, p, time=None, row=None) -> SingularConfigurationError:
        """The error of a SINGULAR status: the condition the C API names (the first of ``margins``
        below its threshold)."""
        thresholds = np.asarray(p)[self.parameters.thresholds]
        margins = np.ascontiguousarray(margins, dtype=float)
        i = self._f["singular_condition"](_ptr(margins), _ptr(np.ascontiguousarray(p, dtype=float)))
        if i < 0:
            raise LibraryError(f"{self.name}: status SINGULAR with every margin above its threshold "
                               f"({margins.tolist()})")
        error = self._singular_error(i, margins[i], thresholds[i], time)
        error.row = row
        if row is not None:
            error.args = (error.args[0] + f" (row {row})",)
        return error

    def _raise(self, status: int, margins, p=None, row=None):
        p = self._p if p is None else p
        where = "" if row is None else f" (row {row})"
        if status == STATUS["SINGULAR"]:
            raise self._singular(status, margins, p, row=row)
        if status == STATUS["BAD_PARAMETER"]:
            raise self._parameter_error(p, where)
        if status == STATUS["NONFINITE_INPUT"]:
            raise ValueError(f"{self.name}: non-finite input{where}")
        if status == STATUS["NONFINITE_OUTPUT"]:
            raise NonFiniteResultError(f"{self.name}: the law gave a non-finite torque from finite "
                                       f"inputs (values too large?){where}")
        raise LibraryError(f"{self.name}: C call failed with status {status} "
                           f"({status_name(status)}){where}")
