"""The regularity policy: margins in physical units, their thresholds and the actuator limits, in one object.

Each output map lists its :class:`Condition` s — ``"platform"`` (det Φ_m ≠ 0, worded and scaled
by the platform: for a differential drive, the output point's distance from the wheel axle in
m), ``"arm"`` (det Φ_r ≠ 0, by the arm: for position outputs the geometric-mean lever arm
``|det Φ_r|^(1/k)`` in m) and, with angle outputs, ``"representation"``. A
:class:`RegularityPolicy` gives each a threshold (its default unless overridden) and the
per-actuator torque limits. The Python law, :func:`~mm_casadi.simulate`, the sweeps, the
pre-flight check and the C API all decide regularity with :func:`singular`: ``|margin| <
threshold`` or NaN is singular.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Condition", "RegularityPolicy", "singular", "first_singular", "TORQUE_LIMIT_POLICIES",
           "QP_PRIORITIES", "QP_SOLVES"]

#: What the law does with a torque beyond a limit (:attr:`RegularityPolicy.on_torque_limit`).
TORQUE_LIMIT_POLICIES = ("refuse", "saturate", "qp")
#: Output priorities of the torque QP: none, arm outputs first, platform outputs first.
QP_PRIORITIES = ("none", "arm", "platform")
#: How the torque QP meets ``qp_priority``: by weights (one QP, in C too) or strictly (two stages, Python).
QP_SOLVES = ("weighted", "lexicographic")


@dataclass(frozen=True)
class Condition:
    """One regularity condition of an output choice.

    Attributes
    ----------
    name : str
        ``"platform"``, ``"arm"`` or ``"representation"``; a platform may add its own (the
        extended law's ``"speed"``, ``"steering"``; ``"castor"`` where ``B*`` can be singular).
    unit : str
        Unit of its margin (``"m"``, or ``""`` when dimensionless or mixed).
    meaning : str
        Words for error messages: what the margin measures and what vanishes with it.
    default_threshold : float
        Threshold used unless a :class:`RegularityPolicy` overrides it.
    """

    name: str
    unit: str
    meaning: str
    default_threshold: float


def singular(margins, thresholds) -> np.ndarray:
    """Boolean mask, same shape as ``margins`` (..., n_conditions): ``|margin| < threshold`` or NaN."""
    with np.errstate(invalid="ignore"):
        return ~(np.abs(np.asarray(margins, dtype=float)) >= np.asarray(thresholds, dtype=float))


def first_singular(margins, thresholds):
    """``(row, condition index)`` of the first singular entry of ``margins`` (N, n_c), or None."""
    mask = singular(np.atleast_2d(margins), thresholds)
    if not mask.any():
        return None
    row = int(np.argmax(mask.any(axis=1)))
    return row, int(np.argmax(mask[row]))


@dataclass(frozen=True)
class RegularityPolicy:
    """Thresholds of the regularity margins and the actuators' limits.

    Parameters
    ----------
    platform, arm, representation : float, optional
        Thresholds on the margins of those conditions, in the condition's unit (see
        :attr:`OutputMap.conditions`); ``None`` keeps the condition's default (for the paper's
        robot 0.02 m from the wheel axle and a 0.01 m lever arm). Shorthands for
        ``by_condition``.
    by_condition : mapping, optional
        Thresholds keyed by condition name, any condition of a law (``{"speed": 0.1}`` for the
        extended law's ``"speed"``, ``{"beta_max": …}``); stored as sorted ``(name, value)`` pairs.
    torque_limits : array_like, optional
        ``|u_i| ≤ torque_limits[i]`` per actuator [N m or N, in ``robot.u_names`` order]; ``inf``
        leaves an actuator unlimited (not with ``"qp"``). A controller given no policy uses its
        robot's own limits (a URDF's ``effort``, :meth:`for_robot`).
    on_torque_limit : {"refuse", "saturate", "qp"}
        ``"refuse"``: a law sample beyond a limit raises :class:`TorqueLimitError` (and stops a
        simulation with an event); ``"saturate"``: it is clipped to the limit, each actuator on
        its own; ``"qp"`` (static law only): the torque within the limits whose output
        accelerations are nearest the decoupled ones (:mod:`mm_casadi.limited`), the decoupled
        torque itself wherever it is within them.
    qp_priority : {"none", "arm", "platform"}
        With ``"qp"``: which outputs keep their decoupled accelerations first (weights of the
        others times :data:`mm_casadi.limited.PRIORITY_RATIO`).
    qp_weights : array_like, optional
        With ``"qp"``: one positive weight per output of ``‖W (ζ − ζ_des)‖²`` (default ones).
    qp_solve : {"weighted", "lexicographic"}
        With ``"qp"``: ``"weighted"`` (one QP, the other outputs' weights times
        :data:`~mm_casadi.limited.PRIORITY_RATIO`; in Python and C) or ``"lexicographic"`` (a
        strict priority in two stages, :func:`~mm_casadi.limited.lexicographic_qp`; needs
        ``qp_priority`` "arm" or "platform"; Python only, no C).
    """

    platform: float | None = None
    arm: float | None = None
    representation: float | None = None
    torque_limits: tuple | None = None
    on_torque_limit: str = "refuse"
    qp_priority: str = "none"
    qp_weights: tuple | None = None
    by_condition: tuple = ()
    qp_solve: str = "weighted"

    def __post_init__(self):
        for name in ("platform", "arm", "representation"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"RegularityPolicy.{name} must be a finite threshold > 0, got {value!r}")
        pairs = dict(self.by_condition.items() if hasattr(self.by_condition, "items") else self.by_condition)
        for name, value in pairs.items():
            if not isinstance(name, str) or isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not (np.isfinite(value) and value > 0):
                raise ValueError(f"RegularityPolicy.by_condition[{name!r}] must be a finite threshold > 0, got {value!r}")
            short = getattr(self, name, None) if name in ("platform", "arm", "representation") else None
            if short is not None and short != value:
                raise ValueError(f"RegularityPolicy: two thresholds for {name!r} ({short} and {value})")
        object.__setattr__(self, "by_condition", tuple(sorted((n, float(v)) for n, v in pairs.items())))
        if self.on_torque_limit not in TORQUE_LIMIT_POLICIES:
            raise ValueError(f"on_torque_limit must be one of {TORQUE_LIMIT_POLICIES}, got {self.on_torque_limit!r}")
        if self.on_torque_limit == "qp" and (self.torque_limits is None or not np.all(np.isfinite(self.torque_limits))):
            raise ValueError("on_torque_limit='qp' needs torque_limits (finite, one per actuator)")
        if self.qp_priority not in QP_PRIORITIES:
            raise ValueError(f"qp_priority must be one of {QP_PRIORITIES}, got {self.qp_priority!r}")
        if self.qp_solve not in QP_SOLVES:
            raise ValueError(f"qp_solve must be one of {QP_SOLVES}, got {self.qp_solve!r}")
        if self.qp_solve == "lexicographic" and self.qp_priority == "none":
            raise ValueError("qp_solve='lexicographic' needs qp_priority 'arm' or 'platform' (which outputs first)")
        if self.qp_weights is not None:
            weights = np.asarray(self.qp_weights, dtype=float).ravel()
            if weights.size == 0 or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
                raise ValueError(f"qp_weights must be finite and > 0 per output, got {self.qp_weights!r}")
            object.__setattr__(self, "qp_weights", tuple(float(v) for v in weights))
        if self.torque_limits is not None:
            limits = np.asarray(self.torque_limits, dtype=float).ravel()
            if limits.size == 0 or not np.all(limits > 0):  # NaN fails too
                raise ValueError(f"torque_limits must be > 0 per actuator (inf: unlimited), got {self.torque_limits!r}")
            object.__setattr__(self, "torque_limits", tuple(float(v) for v in limits))

    @classmethod
    def for_robot(cls, robot, scale: float = 1.0, on_torque_limit: str = "refuse", **options) -> "RegularityPolicy":
        """The policy of ``robot``'s own actuator limits (:attr:`MobileManipulator.actuator_limits`,
        from a URDF's ``effort``), widened by ``scale`` (> 0; ``2`` doubles them).

        Without any finite limit the policy has none. ``options`` are the other fields
        (thresholds ``platform=``, ``arm=``, ..., ``qp_priority=``), as in the constructor.
        """
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"RegularityPolicy.for_robot: scale must be a finite number > 0, got {scale!r}")
        limits = np.asarray(robot.actuator_limits, dtype=float) * scale
        return cls(torque_limits=tuple(limits) if np.isfinite(limits).any() else None,
                   on_torque_limit=on_torque_limit, **options)

    def threshold(self, condition: Condition) -> float:
        """The threshold of ``condition``: the policy's for its name, else its default."""
        given = dict(self.by_condition).get(condition.name)
        if given is None and condition.name in ("platform", "arm", "representation"):
            given = getattr(self, condition.name)
        return float(condition.default_threshold if given is None else given)

    def thresholds(self, conditions) -> np.ndarray:
        """Thresholds for ``conditions`` (a sequence of :class:`Condition`), in their order."""
        return np.array([self.threshold(c) for c in conditions], dtype=float)

    def check_names(self, conditions, owner: str = "the law") -> None:
        """Refuse ``by_condition`` names that are none of ``conditions``.

        Raises
        ------
        ValueError
            Naming the unknown condition and listing those of ``owner``.
        """
        names = [c.name for c in conditions]
        for name, _ in self.by_condition:
            if name not in names:
                raise ValueError(f"RegularityPolicy has a threshold for {name!r}, not a condition of {owner} "
                                 f"(its conditions: {', '.join(names)})")

    def limits(self, nu: int):
        """Torque limits as a vector of length ``nu``, or None."""
        if self.torque_limits is None:
            return None
        if len(self.torque_limits) != nu:
            raise ValueError(f"torque_limits needs {nu} values (one per actuator), got {len(self.torque_limits)}")
        return np.array(self.torque_limits)
