"""The scenario document: every section read, checked and completed with its defaults (data only, no model)."""
from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from ..backends import backend_names
from ..errors import ScenarioFileError
from ..margins import QP_PRIORITIES, QP_SOLVES, TORQUE_LIMIT_POLICIES
from ..registry import ARMS, LAWS, OUTPUT_PARTS, PLATFORMS
from . import types  # noqa: F401  (registers the arm and output-part types)
from .types import locked_joints
from .expressions import ExpressionSyntaxError, parse_expression
from .reader import REQUIRED, Table

__all__ = ["resolve_document", "PLATFORMS", "ARMS", "OUTPUT_PARTS", "LAWS", "law_type", "merge"]


def merge(base, overlay):
    """``overlay`` on ``base``: tables merged key by key, arrays of tables entry by entry (same
    length), anything else replaced (for ``[plant]``'s model mismatch)."""
    if isinstance(base, dict) and isinstance(overlay, dict):
        return {**base, **{k: merge(base[k], v) if k in base else v for k, v in overlay.items()}}
    if isinstance(base, list) and isinstance(overlay, list) and len(base) == len(overlay) \
            and all(isinstance(v, dict) for v in base + overlay):
        return [merge(b, o) for b, o in zip(base, overlay)]
    return overlay


def _platform(t: Table) -> dict:
    cls = PLATFORMS[t.string("type", choices=PLATFORMS.names())]
    defaults = {f.name: f.default for f in dataclasses.fields(cls)
                if f.default is not dataclasses.MISSING} | cls.default_parameters()
    for f in dataclasses.fields(cls):
        if f.name in defaults and (defaults[f.name] is None or isinstance(defaults[f.name], tuple)):
            continue  # per-wheel signs, tensors and limits: from a URDF (robot_from_urdf), not numbers here
        t.number(f.name, defaults.get(f.name, REQUIRED))


def _arm(t: Table, base_dir: Path):
    ARMS[t.string("type", choices=ARMS.names())].read(t, base_dir)


def _whole_urdf(t: Table, base_dir: Path):
    path = (base_dir / t.string("urdf")).resolve()
    if not path.is_file():
        raise t.error("urdf", f"no URDF file {str(path)!r}")
    t.keep("urdf", str(path))
    from ..urdf_robot import URDF_PLATFORMS

    platform = t.string("platform", "unicycle", choices=tuple(URDF_PLATFORMS))
    wheels, steering = t.strings("wheels"), t.strings("steering", None)
    roles, steering_roles = URDF_PLATFORMS[platform]
    if len(wheels) != len(roles):
        raise t.error("wheels", f"needs the {', '.join(roles)} wheel joints, got {wheels!r}")
    if len(steering or ()) != len(steering_roles):
        raise t.error("steering", f"needs the {', '.join(steering_roles) or 'no'} steering joints for {platform!r}, "
                      f"got {steering!r}")
    t.string("tip_link")
    t.string("base_link", None)
    t.strings("casters", None)
    locked_joints(t)
    overrides = t.raw("platform_overrides", {})
    if not isinstance(overrides, dict):
        raise t.error("platform_overrides", f"must be a table of platform parameters, got {overrides!r}")
    table = Table(overrides, t.path("platform_overrides"))
    t.keep("platform_overrides", {key: table.number(key) for key in overrides})


def _output_part(t: Table):
    OUTPUT_PARTS[t.string("type", choices=OUTPUT_PARTS.names())].read(t, None)


def _outputs(t: Table):
    custom = t.has("y1") or t.has("y2")
    preset = t.string("preset", None if custom else "mazur", choices=("mazur", "yamamoto_yun"))
    if preset and custom:
        raise t.error("preset", "give either a preset or y1 and y2, not both")
    if preset == "yamamoto_yun":
        t.numbers("q_r_ref")
    if custom:
        t.string("name", "custom")
        t.number("length", 1.0, positive=True)
        for key in ("y1", "y2"):
            parts = t.tables(key)
            if not parts:
                raise t.error(key, "needs at least one output part")
            for part in parts:
                _output_part(part)


def _gains(t: Table, name):
    return t.numbers(name, scalar=True, positive=True)


def law_type(controller: dict) -> str:
    """The registered law (:data:`~mm_casadi.registry.LAWS`) of a ``[controller]`` table: its
    ``type``, where ``type = "static"`` with ``Ki`` is the integral law (the files' short form)."""
    kind = controller.get("type", "static")
    return "integral" if kind == "static" and controller.get("Ki") is not None else kind


def _controller(t: Table):
    t.string("type", "static", choices=LAWS.names())
    law = LAWS[law_type(t.data)]
    for name in law.parameter_names:
        _gains(t, name)
    for key, _ in law.scenario_options:
        t.numbers(key, None, scalar=True, positive=True)


def _policy(t: Table):
    for name in ("platform", "arm", "representation"):
        t.number(name, None, positive=True)
    by_name = t.table("thresholds", {})  # any condition of the law by its name (checked when it is built)
    for name in list(by_name.data):
        by_name.number(name, positive=True)
    t.numbers("torque_limits", None, positive=True)
    t.number("torque_scale", 1.0, positive=True)  # widens the limits (given, or the robot's own)
    t.string("on_torque_limit", "refuse", choices=TORQUE_LIMIT_POLICIES)
    t.string("qp_priority", "none", choices=QP_PRIORITIES)
    t.string("qp_solve", "weighted", choices=QP_SOLVES)
    t.numbers("qp_weights", None, positive=True)


def _read_table_file(t: Table, base_dir: Path):
    """``(times, values)`` of a CSV table: first column t [s], one column per output; a header
    row of names is skipped."""
    name = t.string("file")
    path = (base_dir / name).resolve()
    try:
        with open(path, newline="") as fh:
            rows = [(n, r) for n, r in enumerate(csv.reader(fh), 1) if r and not r[0].lstrip().startswith("#")]
    except OSError as exc:
        raise t.error("file", f"cannot read the table: {exc.strerror} ({path})") from None
    header = None
    try:
        float(rows[0][1][0])
    except (ValueError, IndexError):
        header, rows = [name.strip() for name in rows[0][1]], rows[1:]
    try:
        table = np.array([[float(v) for v in r] for _, r in rows], dtype=float)
    except ValueError as exc:
        raise t.error("file", f"{path}: not a table of numbers ({exc})") from None
    if table.ndim != 2 or table.shape[1] < 2:
        raise t.error("file", f"{path}: needs a column t and one column per output")
    bad = np.argwhere(~np.isfinite(table))
    if bad.size:
        i, j = bad[0]
        column = f"column {j + 1}" + (f" ({header[j]})" if header and j < len(header) else "")
        raise t.error("file", f"{path}:{rows[i][0]}: row {i + 1}, {column} is {table[i, j]}: the table must be finite")
    return table[:, 0], table[:, 1:]


def _trajectory(t: Table, base_dir: Path):
    t.string("name", "desired", identifier=True)
    forms = [k for k in ("y", "times", "file") if t.has(k)]
    if len(forms) != 1:
        raise t.error(None, "needs exactly one of y (expressions of t), times + values (a table) "
                      "or file (a CSV table)" + (f"; got {', '.join(forms)}" if forms else ""))
    if forms == ["y"]:
        entries = t.raw("y")
        if not isinstance(entries, list) or not entries:
            raise t.error("y", "must be a non-empty array of expressions of t")
        import casadi as ca

        symbols = {"t": ca.SX.sym("t")}
        for i, e in enumerate(entries):
            if isinstance(e, bool) or not isinstance(e, (str, int, float)):
                raise t.error(f"y[{i}]", f"must be an expression of t or a number, got {e!r}")
            try:
                parse_expression(str(e), symbols)
            except ExpressionSyntaxError as exc:
                raise t.error(f"y[{i}]", str(exc)) from None
        t.keep("y", [str(e) if isinstance(e, str) else float(e) for e in entries])
        if t.has("orientation"):  # R_d(t) of an orientation-error output: a quaternion or a matrix
            rows = t.raw("orientation")
            if not isinstance(rows, list) or len(rows) not in (4, 9):
                raise t.error("orientation", "needs a quaternion (w, x, y, z: 4 expressions of t) or R_d "
                              "(9 expressions of t, row by row)")
            for i, e in enumerate(rows):
                try:
                    parse_expression(str(e), symbols)
                except ExpressionSyntaxError as exc:
                    raise t.error(f"orientation[{i}]", str(exc)) from None
            t.keep("orientation", [str(e) for e in rows])
            t.integer("orientation_row", len(entries), minimum=0)
        return
    if forms == ["file"]:
        times, values = _read_table_file(t, base_dir)
        t.resolved.pop("file")  # the resolved document holds the table itself
    else:
        times = np.asarray(t.numbers("times"))
        raw = t.raw("values")
        if not isinstance(raw, list) or len(raw) != len(times):
            raise t.error("values", f"needs one row per entry of times ({len(times)})")
        rows = [Table({f"values[{i}]": r}, t.key).numbers(f"values[{i}]") for i, r in enumerate(raw)]  # values[i][j]
        if len({len(r) for r in rows}) != 1:
            raise t.error("values", "rows must have the same length (one entry per output)")
        values = np.array(rows)
    degree = t.integer("degree", 5, minimum=1)
    if degree not in (1, 3, 5, 7):
        raise t.error("degree", f"must be 1, 3, 5 or 7 (odd), got {degree}")
    if len(times) < degree + 1:
        raise t.error("times", f"a degree-{degree} spline needs at least {degree + 1} samples, got {len(times)}")
    if np.any(np.diff(times) <= 0):
        raise t.error("times", "must be strictly increasing")
    t.keep("times", [float(v) for v in times])
    t.keep("values", values.tolist())


def _initial(t: Table):
    if t.has("q"):
        t.numbers("q")
    else:
        t.numbers("pose")
        t.numbers("arm_seed")
    t.numbers("z", None)
    t.numbers("controller_state", None)


def _run(t: Table):
    t.number("t_final", 10.0, positive=True)
    t.string("method", "cvodes", choices=backend_names())  # the registered integrators (mm_casadi.backends)
    t.number("dt", 1e-3, positive=True)
    t.number("output_dt", None, positive=True)  # keep every output_dt [s] only (a multiple of dt)
    t.number("rtol", 1e-12, positive=True)
    t.number("atol", 1e-12, positive=True)
    t.integer("chunk", 250, minimum=1)
    t.boolean("preflight", True)
    noise = t.numbers("noise_std", 0.0, scalar=True, nonnegative=True)
    t.integer("seed", 0, minimum=0)
    period = t.number("control_period", None, positive=True)  # sampled-data control, held inputs [s]
    t.integer("delay", 0, minimum=0)
    t.string("predictor", None, choices=("mid", "end"))
    if period is None and (t.resolved["delay"] or "predictor" in t.resolved):
        raise t.error("delay" if t.resolved["delay"] else "predictor", "needs run.control_period (sampled-data control)")
    if np.any(np.asarray(noise) > 0) and t.resolved["method"] != "rk4":
        raise t.error("noise_std", "measurement noise is a sampled signal: needs method = \"rk4\"")
    if t.resolved["t_final"] < t.resolved["dt"]:
        raise t.error("dt", f"must not exceed t_final = {t.resolved['t_final']}")


def _sweep(t: Table):
    t.strings("joints", None)
    t.integer("resolution", 181, minimum=2)
    t.number("plane_z", 0.0)


def resolve_document(raw: dict, base_dir=".") -> dict:
    """Check a scenario document (as read from TOML or JSON) and fill in every default.

    Parameters
    ----------
    raw : dict
        The document.
    base_dir : path
        Directory that relative file names (URDF, tables) are relative to.

    Returns
    -------
    dict
        The resolved document: every key present, numbers as floats, files as absolute paths
        (tables inlined). Entries that depend on the robot (the initial state) are completed by
        :func:`~mm_casadi.scenario_file.build.build_run`.

    Raises
    ------
    ScenarioFileError
        The key path of the first unknown key, wrong type, impossible value or unsafe expression.
    """
    base_dir = Path(base_dir)
    doc = Table(raw)
    doc.string("name", "scenario")
    robot = doc.table("robot", {})
    robot.string("name", "robot", identifier=True)
    robot.number("gravity", 9.81, nonnegative=True)
    if robot.has("urdf"):  # the whole robot from one URDF: robot_from_urdf
        _whole_urdf(robot, base_dir)
        for key in ("platform", "arm"):
            if doc.has(key):
                raise doc.error(key, "not with robot.urdf: the platform and the arm come from the file "
                                "(platform parameters the file lacks go in robot.platform_overrides)")
    else:
        _platform(doc.table("platform"))
        _arm(doc.table("arm"), base_dir)
    _outputs(doc.table("outputs", {}))
    _controller(doc.table("controller"))
    _policy(doc.table("policy", {}))
    _trajectory(doc.table("trajectory"), base_dir)
    _initial(doc.table("initial"))
    _run(doc.table("run", {}))
    plant = doc.table("plant", {})
    for key, reader in (("platform", _platform), ("arm", lambda t: _arm(t, base_dir))):
        if plant.has(key):
            overlay = plant.raw(key)
            if not isinstance(overlay, dict):
                raise plant.error(key, "must be a table of overrides")
            part = Table(merge(raw.get(key, {}), overlay), plant.path(key))
            reader(part)
            plant.keep(key, part.finish())
    plant.number("gravity", None, nonnegative=True)
    _sweep(doc.table("sweep", {}))
    resolved = doc.finish()
    if resolved["trajectory"].get("times") and resolved["run"]["t_final"] > resolved["trajectory"]["times"][-1]:
        raise ScenarioFileError("run.t_final", f"{resolved['run']['t_final']} s runs past the table's last "
                                f"time {resolved['trajectory']['times'][-1]} s (trajectory.times)")
    return resolved
