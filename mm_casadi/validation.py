"""Argument checks shared by the public entry points: shapes, dtypes, finiteness, signs."""
from __future__ import annotations

import numpy as np

__all__ = ["as_vector", "as_batch", "as_gains", "as_positive", "as_limits", "as_steps"]


def _as_float_array(name: str, value) -> np.ndarray:
    if isinstance(value, (str, bytes)) or value is None:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}")
    try:
        array = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} must be a numeric array: {exc}") from None
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise ValueError(f"{name} must be numeric, got dtype {array.dtype}")
    if np.iscomplexobj(array):
        raise ValueError(f"{name} must be real, got complex values")
    return array.astype(float, copy=False)  # no copy when it is float64 already


def as_vector(name: str, value, size: int) -> np.ndarray:
    """``value`` as a finite float vector of length ``size``; ``ValueError`` naming ``name``."""
    array = _as_float_array(name, value)
    if array.shape not in ((size,), (size, 1)):
        raise ValueError(f"{name} must have shape ({size},), got {array.shape}")
    array = array.reshape(size)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array}")
    return array


def as_batch(name: str, value, columns: int, rows: int | None = None,
             check_finite: bool = True) -> np.ndarray:
    """``value`` as a C-contiguous float array of shape (N, columns), finite unless
    ``check_finite`` is off (for callers whose C code checks every row itself)."""
    array = _as_float_array(name, value)
    if array.ndim != 2 or array.shape[1] != columns or (rows is not None and array.shape[0] != rows):
        want = f"({rows if rows is not None else 'N'}, {columns})"
        raise ValueError(f"{name} must have shape {want}, got {array.shape}")
    if check_finite and not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(f"{name} must be finite: row {bad[0]}, column {bad[1]} is {array[tuple(bad)]}")
    return np.ascontiguousarray(array)


def as_gains(name: str, value, size: int) -> np.ndarray:
    """A scalar or per-output gain as a positive finite vector of length ``size``."""
    array = _as_float_array(name, value)
    if array.ndim == 0:
        array = np.full(size, float(array))
    array = as_vector(name, array, size)
    if np.any(array <= 0):
        raise ValueError(f"{name} must be > 0 for every output, got {array}")
    return array


def as_positive(name: str, value) -> float:
    """A positive finite scalar."""
    array = _as_float_array(name, value)
    if array.ndim != 0 or not np.isfinite(array) or array <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(array)


def as_limits(name: str, value, size: int) -> tuple:
    """``size`` actuator or speed limits, each > 0 (inf: unlimited; NaN refused), as a tuple of floats."""
    array = _as_float_array(name, value)
    if array.shape != (size,) or not np.all(array > 0):
        count = {2: "two", 3: "three"}.get(size, str(size))
        raise ValueError(f"{name} must be {count} values > 0 (inf: unlimited), got {value!r}")
    return tuple(float(v) for v in array)


def as_steps(t_final, dt) -> tuple:
    """``(t_final, dt, n)`` with ``n = t_final / dt`` a positive whole number of steps."""
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    n = int(round(t_final / dt))
    if n < 1 or abs(n * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ValueError(f"t_final ({t_final}) must be a positive multiple of dt ({dt})")
    return t_final, dt, n
