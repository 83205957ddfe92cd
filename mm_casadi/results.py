"""Results of a closed-loop simulation: sampled signals, the event that stopped it, CSV."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .error_dynamics import closed_form_error
from .errors import SingularConfigurationError

__all__ = ["SimulationResult", "SingularityEvent", "Switch", "strict_json", "result_from_states"]


@dataclass(frozen=True, eq=False)
class SingularityEvent:
    """Why a simulation stopped early.

    Attributes
    ----------
    condition : str
        A regularity condition (``"platform"``, ``"arm"``, ...), ``"torque_limit"`` or
        ``"integrator_failure"``.
    time : float
        First output time at which it was detected [s].
    margin : float
        The determinant there (NaN for an integrator failure).
    message : str
        Human-readable explanation.
    """

    condition: str
    time: float
    margin: float
    message: str

    @classmethod
    def from_error(cls, error) -> "SingularityEvent":
        """The event of a :class:`SingularConfigurationError` (condition, time, margin, message)."""
        return cls(error.condition, float(error.time), float(error.value), str(error))

    @classmethod
    def singular(cls, condition: str, time: float, value: float, threshold: float,
                 model: str) -> "SingularityEvent":
        """The event of a determinant ``condition`` below ``threshold`` at ``time``."""
        error = SingularConfigurationError(condition, float(value), threshold, float(time), model)
        return cls(condition, float(time), float(value), str(error))


@dataclass(frozen=True, eq=False)
class Switch:
    """A mode switch of a hybrid law's run: at ``time`` [s] from ``source`` to ``target``; the
    inputs the two modes' laws give at the switching state (``u_before``, ``u_after``)."""

    time: float
    source: str
    target: str
    u_before: tuple
    u_after: tuple

    @property
    def torque_jump(self) -> np.ndarray:
        """``u_after − u_before`` [N m, N]: the inputs' change at the switch."""
        return np.subtract(self.u_after, self.u_before)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A closed-loop response sampled on ``t`` (N samples), python-control style.

    Attributes
    ----------
    t : numpy.ndarray (N,)
        Sample times [s].
    q, z : numpy.ndarray (N, nq), (N, nz)
        Coordinates and auxiliary velocities (SI units of each).
    y, yd, e : numpy.ndarray (N, ny)
        Outputs, desired outputs and errors ``e = y − yd``.
    y_dot, yd_dot, e_dot : numpy.ndarray (N, ny)
        Their rates.
    u : numpy.ndarray (N, nz)
        Inputs the controller applied [N m or N].
    det_Phi_m, det_Phi_r : numpy.ndarray (N,)
        Margins of the controller's model.
    q_names, z_names : tuple of str
        Names of the coordinates and velocities.
    method : str
        The integrator (``"cvodes"``, ``"rk4"``, ``"sampled_rk4"``, …).
    event : SingularityEvent or None
        ``None`` when the run reached ``t_final``, else what stopped it (the arrays then end at
        the last regular sample).
    controller_state : numpy.ndarray (N, n_state) or None
        The state of a controller with one of its own (e.g. the integrators of an
        ``ExtendedController``).
    Kp, Kd : numpy.ndarray (ny,) or None
        Gains of a controller with the error dynamics ``ë + K_d ė + K_p e = 0`` (``None`` when
        unknown, e.g. loaded from a CSV, or for another controller), which :meth:`closed_form`
        uses.
    y_labels, u_labels : tuple of str
        Names of the outputs (``X, Y, x_p, …``) and inputs (``tau_R, …``).
    y_units, u_units : tuple of str
        Their units (``m``, ``rad``; ``N m``, ``N``).
    modes : tuple of str
        The modes of a hybrid law (``()`` otherwise).
    mode : numpy.ndarray (N,) of int or None
        The index into ``modes`` of the mode active at each sample.
    switches : tuple of Switch
        Each switch of the run (the switching sample is the target mode's first, with its reset
        ξ and its law's input).

    Save and read back with :meth:`save` / :meth:`load`: ``.npz`` keeps everything, ``.csv``
    (:meth:`to_csv`, the documented columns) keeps the sampled signals but not the rates,
    gains or event.
    """

    t: np.ndarray
    q: np.ndarray
    z: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    e: np.ndarray
    y_dot: np.ndarray
    yd_dot: np.ndarray
    e_dot: np.ndarray
    u: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    q_names: tuple
    z_names: tuple
    method: str
    event: SingularityEvent | None = None
    controller_state: np.ndarray | None = None
    Kp: np.ndarray | None = None
    Kd: np.ndarray | None = None
    y_labels: tuple = ()
    u_labels: tuple = ()
    y_units: tuple = ()
    u_units: tuple = ()
    modes: tuple = ()
    mode: np.ndarray | None = None
    switches: tuple = ()

    @classmethod
    def assemble(cls, plant, t, X, y, y_dot, yd, yd_dot, u, det_Phi_m, det_Phi_r, method,
                 event=None, controller_state=None, y_labels=(), gains=None, y_units=()) -> "SimulationResult":
        """A result from sampled arrays (errors are formed here); ``gains = (Kp, Kd)`` of a
        controller whose errors obey ``ë + K_d ė + K_p e = 0``, if it is one."""
        Kp, Kd = (None, None) if gains is None else (np.array(g, dtype=float) for g in gains)
        return cls(t=t, q=X[:, :plant.nq], z=X[:, plant.nq:], y=y, yd=yd, e=y - yd, y_dot=y_dot,
                   yd_dot=yd_dot, e_dot=y_dot - yd_dot, u=u, det_Phi_m=np.asarray(det_Phi_m).ravel(),
                   det_Phi_r=np.asarray(det_Phi_r).ravel(), q_names=plant.q_names,
                   z_names=plant.z_names, method=method, event=event, controller_state=controller_state,
                   Kp=Kp, Kd=Kd, y_labels=tuple(y_labels), u_labels=tuple(plant.u_names),
                   y_units=tuple(y_units), u_units=tuple(getattr(plant, "u_units", ())))

    @property
    def completed(self) -> bool:
        return self.event is None

    @property
    def t_switch(self) -> tuple:
        """The times of the hybrid law's switches [s] (``()`` for a law that does not switch)."""
        return tuple(switch.time for switch in self.switches)

    def in_mode(self, mode: str) -> "SimulationResult":
        """The samples in ``mode`` of a hybrid law's run (one contiguous stretch), as a result of
        its own (e.g. for the closed form of the mode's law from its first sample).

        Raises
        ------
        ValueError
            A mode the run's law does not have, or one it never entered.
        """
        if mode not in self.modes:
            raise ValueError(f"no mode {mode!r} in this result (modes: {', '.join(self.modes) or 'none'})")
        rows = np.flatnonzero(self.mode == self.modes.index(mode))
        if not rows.size:
            raise ValueError(f"the run never entered mode {mode!r}")
        cut = slice(rows[0], rows[-1] + 1)
        arrays = {k: getattr(self, k)[cut] for k in (*_ARRAYS, "mode")}
        state = None if self.controller_state is None else self.controller_state[cut]
        event = self.event if rows[-1] == self.t.size - 1 else None
        return dataclasses.replace(self, **arrays, controller_state=state, event=event)

    @property
    def output_labels(self) -> tuple:
        """``y_labels``, or ``y1 … y<ny>`` when the result does not know them."""
        return self.y_labels or tuple(f"y{i + 1}" for i in range(self.y.shape[1]))

    @property
    def input_labels(self) -> tuple:
        """``u_labels``, or ``u1 … u<nz>`` when the result does not know them."""
        return self.u_labels or tuple(f"u{i + 1}" for i in range(self.u.shape[1]))

    @property
    def output_units(self) -> tuple:
        """``y_units``, or ``""`` per output when the result does not know them."""
        return self.y_units or ("",) * self.y.shape[1]

    @property
    def input_units(self) -> tuple:
        """``u_units``, or ``""`` per input when the result does not know them."""
        return self.u_units or ("",) * self.u.shape[1]

    def _gains(self, Kp, Kd) -> tuple:
        Kp = self.Kp if Kp is None else Kp
        Kd = self.Kd if Kd is None else Kd
        if Kp is None or Kd is None:
            raise ValueError("this result carries no gains (loaded from a CSV?): pass Kp and Kd")
        return Kp, Kd

    def closed_form(self, Kp=None, Kd=None) -> np.ndarray:
        """The errors an exact model must show: ``ë + K_d ė + K_p e = 0`` from ``e(0)``, ``ė(0)``.

        The gains default to the ones the result was simulated with.
        """
        Kp, Kd = self._gains(Kp, Kd)
        if not np.all(np.isfinite(self.e_dot[0])):
            raise ValueError("this result has no output rates (loaded from a CSV?): "
                             "save and load it as .npz for the closed form")
        return closed_form_error(self.e[0], self.e_dot[0], Kp, Kd, self.t - self.t[0])

    def summary(self, Kp=None, Kd=None, closed_form=None) -> dict:
        """Plain-number digest: final and peak errors, deviation from the closed form, margins.

        Strict JSON as it is: a value that is not a finite number (the margin of an integrator
        failure, say) is ``None``. ``t_reached`` is the last sample's time; the lists follow
        ``output_labels`` and ``input_labels``. ``closed_form`` (N, ny), when given, is the
        law's own closed form (:meth:`~mm_casadi.laws.ControlLaw.closed_form`) instead of the
        second-order one with ``Kp``, ``Kd``; where it is NaN (a hybrid law's start-up mode has
        none) the deviation is not counted. A hybrid law's run adds ``modes`` and ``switches``.
        """
        closed_form = self.closed_form(Kp, Kd) if closed_form is None else np.asarray(closed_form, float)
        theta = self.q[:, self.q_names.index("theta")] if "theta" in self.q_names else None
        return strict_json({
            "method": self.method,
            "t_reached": float(self.t[-1]),
            "completed": self.completed,
            "event": None if self.event is None else asdict(self.event),
            "output_labels": list(self.output_labels),
            "output_units": list(self.output_units),
            "input_labels": list(self.input_labels),
            "input_units": list(self.input_units),
            "final_abs_error": np.abs(self.e[-1]).tolist(),
            "max_abs_error": np.abs(self.e).max(axis=0).tolist(),
            "max_deviation_from_closed_form": _nanmax(np.abs(self.e - closed_form)),
            "min_abs_det_Phi_m": float(np.abs(self.det_Phi_m).min()),
            "min_abs_det_Phi_r": float(np.abs(self.det_Phi_r).min()),
            "heading_range": None if theta is None else [float(theta.min()), float(theta.max())],
            "max_abs_u": np.abs(self.u).max(axis=0).tolist(),
        } | ({"modes": list(self.modes), "switches": [asdict(sw) for sw in self.switches]} if self.modes else {}))

    def csv_header(self) -> list:
        ny = self.y.shape[1]
        return (["t", *self.q_names, *self.z_names] + [f"y{i + 1}" for i in range(ny)]
                + [f"yd{i + 1}" for i in range(ny)] + [f"e{i + 1}" for i in range(ny)]
                + [f"u{i + 1}" for i in range(self.u.shape[1])] + ["det_Phi_m", "det_Phi_r"])

    def csv_units(self, robot=None) -> list:
        """The unit of each column of :meth:`csv_header`: ``q`` and ``z`` from ``robot`` (the
        simulated model; ``""`` without it), the outputs' and inputs' own, ``""`` for the
        determinants (their units depend on the outputs: see the conditions)."""
        q_units = list(robot.q_units) if robot is not None else [""] * self.q.shape[1]
        z_units = list(robot.z_units) if robot is not None else [""] * self.z.shape[1]
        y = list(self.output_units)
        return ["s", *q_units, *z_units, *y, *y, *y, *self.input_units, "", ""]

    def to_csv(self, path) -> None:
        """Write one row per sample, columns as :meth:`csv_header` (SI units)."""
        table = np.column_stack([self.t, self.q, self.z, self.y, self.yd, self.e, self.u,
                                 self.det_Phi_m, self.det_Phi_r])
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.csv_header())
            writer.writerows(table.tolist())

    def save(self, path) -> None:
        """Write the result to ``path``: ``.npz`` (everything, compressed, no pickles) or
        ``.csv`` (:meth:`to_csv`)."""
        suffix = _suffix(path)
        if suffix == ".csv":
            return self.to_csv(path)
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        text = {k: json.dumps(list(getattr(self, k))) for k in _NAMES}
        meta = {"method": self.method, "event": None if self.event is None else asdict(self.event),
                "modes": list(self.modes), "switches": [asdict(sw) for sw in self.switches]}
        # (meta is internal: json's NaN extension keeps an integrator failure's NaN margin)
        gains = {k: getattr(self, k) for k in _OPTIONAL if getattr(self, k) is not None}
        np.savez_compressed(path, **arrays, **gains, **{k: np.array(v) for k, v in text.items()},
                            meta=np.array(json.dumps(meta)))

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """Read a result written by :meth:`save` or :meth:`to_csv` (by the file's suffix).

        From a CSV the rates ``y_dot``, ``yd_dot``, ``e_dot`` are NaN and the gains, labels
        and event unknown (``method == "csv"``).

        Raises
        ------
        ValueError
            A suffix other than ``.npz`` / ``.csv``, or a file that is not such a result.
        """
        suffix = _suffix(path)
        try:
            return _load_npz(cls, path) if suffix == ".npz" else _load_csv(cls, path)
        except (KeyError, IndexError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not a simulation result written by mm_casadi ({exc})") from None


_ARRAYS = ("t", "q", "z", "y", "yd", "e", "y_dot", "yd_dot", "e_dot", "u", "det_Phi_m", "det_Phi_r")
_NAMES = ("q_names", "z_names", "y_labels", "u_labels", "y_units", "u_units")

_OPTIONAL = ("Kp", "Kd", "controller_state", "mode")


def _nanmax(values) -> float:
    """The largest finite-or-not entry of ``values`` ignoring NaN (NaN when all are)."""
    return float(np.nanmax(values)) if not np.all(np.isnan(values)) else float("nan")


def _suffix(path) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in (".npz", ".csv"):
        raise ValueError(f"a result file must end in .npz or .csv, got {str(path)!r}")
    return suffix


def strict_json(value):
    """``value`` (nested dicts, lists and numbers) with every non-finite float replaced by
    ``None``: strict JSON has no NaN or Infinity (``JSON.parse`` refuses them)."""
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _load_npz(cls, path) -> SimulationResult:
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        gains = {k: data[k] for k in _OPTIONAL if k in data.files}
        names = {k: tuple(json.loads(str(data[k]))) for k in _NAMES if k in data.files}
        event = meta["event"]
        return cls(**{k: data[k] for k in _ARRAYS}, **names, **gains, method=meta["method"],
                   event=None if event is None else SingularityEvent(**event), modes=tuple(meta.get("modes", ())),
                   switches=tuple(Switch(**{k: tuple(v) if isinstance(v, list) else v for k, v in sw.items()})
                                  for sw in meta.get("switches", ())))


def _load_csv(cls, path) -> SimulationResult:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, table = rows[0], np.array(rows[1:], dtype=float).reshape(len(rows) - 1, len(rows[0]))
    column = {name: i for i, name in enumerate(header)}
    ny = sum(1 for name in header if re.fullmatch(r"yd\d+", name))
    nz = sum(1 for name in header if re.fullmatch(r"u\d+", name))
    first_y = column["y1"]
    state_names = header[1:first_y]
    q_names, z_names = tuple(state_names[:len(state_names) - nz]), tuple(state_names[len(state_names) - nz:])
    block = lambda prefix, n: table[:, [column[f"{prefix}{i + 1}"] for i in range(n)]]  # noqa: E731
    nan = np.full((table.shape[0], ny), np.nan)
    return cls(t=table[:, 0], q=table[:, 1:1 + len(q_names)], z=table[:, 1 + len(q_names):first_y],
               y=block("y", ny), yd=block("yd", ny), e=block("e", ny), y_dot=nan, yd_dot=nan.copy(),
               e_dot=nan.copy(), u=block("u", nz), det_Phi_m=table[:, column["det_Phi_m"]],
               det_Phi_r=table[:, column["det_Phi_r"]], q_names=q_names, z_names=z_names, method="csv")


def result_from_states(plant, controller, trajectory, t, X, method, event=None, u=None) -> SimulationResult:
    """Evaluate outputs, errors and margins along sampled states ``X`` (N, nq + nz, then the
    controller's own state if it has one); the inputs ``u`` (N, nz) default to the controller's
    law at the exact states (a controller with a state needs them given)."""
    n, nx, nc = X.shape[0], plant.nq + plant.nz, controller.n_state
    q, z = X[:, :plant.nq], X[:, plant.nq:nx]
    outputs = controller.outputs
    plant_outputs = outputs if plant is controller.robot else outputs.rebuild(plant)
    yd, yd_dot, yd_ddot = trajectory(t)
    y = np.asarray(plant_outputs.functions["y"].map(n)(q.T)).T
    det_m, det_r, Phi = plant_outputs.functions["margins"].map(n)(q.T)
    y_dot = np.einsum("inj,nj->ni", np.asarray(Phi).reshape(outputs.ny, n, plant.nz), z)
    shown_yd, shown_yd_dot = yd, yd_dot
    if outputs.references:  # orientation errors: the output is e itself, its desired value 0
        e, e_dot, _ = (np.asarray(v).T for v in plant_outputs.functions["error"].map(n)(q.T, z.T, yd.T, yd_dot.T))
        rows = np.concatenate([np.arange(r, r + 3) for r, _ in outputs.references])
        y[:, rows], y_dot[:, rows] = e[:, rows], e_dot[:, rows]
        shown_yd, shown_yd_dot = yd.copy(), yd_dot.copy()
        shown_yd[:, rows] = shown_yd_dot[:, rows] = 0.0
    if nc or plant is not controller.robot:  # the law's own determinants (of its model; may depend on z)
        det_m, det_r = controller.determinants(q, z)
    if u is None:
        u = _inputs_along(controller, trajectory, t, X[:, :nx], X[:, nx:])
    return SimulationResult.assemble(plant, t, X[:, :nx], y, y_dot, shown_yd, shown_yd_dot, u, det_m, det_r, method,
                                     event, controller_state=X[:, nx:] if nc else None,
                                     y_labels=outputs.labels, gains=controller.result_gains(), y_units=outputs.units)


def _inputs_along(controller, trajectory, t, X, Xi) -> np.ndarray:
    """The law's inputs (N, nz) at the states ``X`` (N, nq + nz) and law states ``Xi`` (N, n_state)."""
    robot = controller.robot
    ts, x, xi = ca.MX.sym("t"), ca.MX.sym("x", robot.nq + robot.nz), ca.MX.sym("xi", controller.n_state)
    u = controller.feedback(x[:robot.nq], x[robot.nq:], xi, ts, trajectory)[0]
    law = ca.Function("law_along", [ts, x, xi], [u])
    law = law.expand() if controller.is_sx else law
    return np.asarray(law.map(t.size)(t[None, :], X.T, Xi.T)).T
