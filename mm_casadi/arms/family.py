"""A family of DH chains of any length, for scale studies and the recursive route's tests."""
from __future__ import annotations

import numpy as np

from .serial import SerialArm

__all__ = ["dh_family_rows", "dh_family_arm"]


def dh_family_rows(n: int) -> list:
    """``n`` revolute DH rows: a vertical column, then links alternating ``α = ±π/2`` with
    offsets and lengths that shrink toward the tip (a generic, non-planar chain: no two
    consecutive axes parallel, every link with an off-axis mass centre and a full inertia).

    Lengths [m], masses [kg] and inertias [kg m^2] are ours (a 0.1–0.3 m, 0.3–2 kg arm).
    Joint limits ±(π − 0.2) rad, so tests can sample states at the limits.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"a DH family chain needs n >= 1 joints, got {n!r}")
    rows = []
    for i in range(n):
        scale = 1.0 / (1.0 + 0.25 * i)
        mass = 2.0 * scale
        a = 0.0 if i == 0 else 0.25 * scale
        d = 0.3 if i == 0 else 0.05 * scale * (-1) ** i
        alpha = np.pi / 2 if i % 2 == 0 else -np.pi / 2
        I = mass * 0.01 * scale
        rows.append(dict(name=f"q{i + 1}", type="revolute", a=a, d=d, alpha=alpha, theta=0.1 * i,
                         mass=mass, com=(-0.4 * a, 0.02 * scale, 0.01),
                         inertia=(I, 0.1 * I, 0.05 * I, 1.2 * I, -0.02 * I, 0.8 * I),
                         limits=(-np.pi + 0.2, np.pi - 0.2)))
    return rows


def dh_family_arm(n: int, mount=(0.15, 0.0, 0.25)) -> SerialArm:
    """The ``n``-joint chain of :func:`dh_family_rows` with a 0.1 m tool, mounted ahead of the axle."""
    return SerialArm.from_dh(dh_family_rows(n), mount=mount, tool=(0.0, 0.0, 0.1))
