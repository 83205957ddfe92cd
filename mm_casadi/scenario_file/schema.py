"""The scenario document: every section read, checked and completed with its defaults (data only, no model)."""
from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from ..arms import RTRArm
from ..errors import ScenarioFileError
from ..margins import QP_PRIORITIES, TORQUE_LIMIT_POLICIES
from ..parameters import RobotParameters
from ..platforms import CarLikePlatform, DualSteerPlatform, OmniPlatform, SteeredWheelPlatform, UnicyclePlatform
from .expressions import ExpressionSyntaxError, parse_expression
from .reader import REQUIRED, Table

__all__ = ["resolve_document", "PLATFORMS", "ARMS", "OUTPUT_PARTS", "merge"]

#: Platform classes by their ``platform.type``.
PLATFORMS = {"unicycle": UnicyclePlatform, "omni": OmniPlatform, "car_like": CarLikePlatform,
             "dual_steer": DualSteerPlatform, "steered_wheel": SteeredWheelPlatform}
#: Arm descriptions by their ``arm.type``.
ARMS = ("rtr", "dh", "urdf")
#: Output parts by their ``type`` in ``outputs.y1`` / ``outputs.y2``.
OUTPUT_PARTS = ("world_point", "platform_point", "heading", "tool_angle", "joint_coordinates", "expression")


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
    kind = t.string("type", choices=tuple(PLATFORMS))
    cls = PLATFORMS[kind]
    defaults = {f.name: f.default for f in dataclasses.fields(cls)
                if f.default is not dataclasses.MISSING} | cls.default_parameters()
    for f in dataclasses.fields(cls):
        t.number(f.name, defaults.get(f.name, REQUIRED))


def _vector3(t: Table, name):
    return t.numbers(name, [0.0, 0.0, 0.0], size=3)


def _arm(t: Table, base_dir: Path):
    kind = t.string("type", choices=ARMS)
    if kind == "rtr":
        P = RobotParameters()
        for f in dataclasses.fields(RTRArm):
            t.number(f.name, getattr(P, f.name))
        return
    _vector3(t, "mount")
    _vector3(t, "mount_rpy")
    if kind == "dh":
        _vector3(t, "tool")
        for i, row in enumerate(t.tables("joints")):
            row.string("name", f"q{i + 1}")
            row.string("type", "revolute", choices=("revolute", "prismatic"))
            for key in ("d", "theta", "a", "alpha"):
                row.number(key, 0.0)
            row.number("mass", 0.0, nonnegative=True)
            _vector3(row, "com")
            inertia = row.raw("inertia", [0.0, 0.0, 0.0])
            if isinstance(inertia, list) and inertia and all(isinstance(r, list) for r in inertia):
                row.keep("inertia", [Table({"row": r}, f"{row.path('inertia')}[{k}]").numbers("row", size=3)
                                     for k, r in enumerate(inertia)])
            else:
                values = row.numbers("inertia", [0.0, 0.0, 0.0])
                if len(values) not in (3, 6):
                    raise row.error("inertia", f"needs 3 principal, 6 URDF (ixx, ixy, ixz, iyy, iyz, izz) "
                                    f"or 3×3 values, got {len(values)}")
            limits = row.numbers("limits", None, size=2)
            if limits is not None and not limits[0] <= limits[1]:
                raise row.error("limits", f"lower limit {limits[0]} > upper {limits[1]}")
        if not t.data.get("joints"):
            raise t.error("joints", "needs at least one joint row")
    else:
        file = t.string("file")
        path = (base_dir / file).resolve()
        if not path.is_file():
            raise t.error("file", f"no URDF file {str(path)!r}")
        t.keep("file", str(path))
        t.string("base_link", None)
        t.string("tip_link", None)


def _output_part(t: Table):
    kind = t.string("type", choices=OUTPUT_PARTS)
    if kind in ("world_point", "platform_point"):
        t.string("frame", "tool")
        _vector3(t, "offset")
        t.string("axes", "XY" if kind == "world_point" else "xyz")
        t.string("name", "")
    elif kind == "tool_angle":
        t.string("angle", "yaw", choices=("yaw", "pitch"))
        t.string("frame", "tool")
        t.string("relative_to", "platform", choices=("platform", "world"))
    elif kind == "joint_coordinates":
        t.strings("names", None)
    elif kind == "expression":
        t.strings("expr")
        t.strings("labels")
        if len(t.data["expr"]) != len(t.data["labels"]):
            raise t.error("labels", f"needs one label per entry of expr ({len(t.data['expr'])})")


def _outputs(t: Table):
    custom = t.has("y1") or t.has("y2")
    preset = t.string("preset", None if custom else "mazur", choices=("mazur", "yamamoto_yun"))
    if preset and custom:
        raise t.error("preset", "give either a preset or y1 and y2, not both")
    if preset == "yamamoto_yun":
        t.numbers("q_r_ref")
    if custom:
        t.string("name", "custom")
        for key in ("y1", "y2"):
            parts = t.tables(key)
            if not parts:
                raise t.error(key, "needs at least one output part")
            for part in parts:
                _output_part(part)


def _gains(t: Table, name):
    return t.numbers(name, scalar=True, positive=True)


def _controller(t: Table):
    kind = t.string("type", "static", choices=("static", "extended"))
    if kind == "static":
        _gains(t, "Kp")
        _gains(t, "Kd")
        t.numbers("Ki", None, scalar=True, positive=True)  # integral action (mm_casadi.integral)
        t.numbers("integral_band", None, scalar=True, positive=True)
    else:
        for name in ("K0", "K1", "K2"):
            _gains(t, name)
        t.number("v_min", None, positive=True)


def _policy(t: Table):
    for name in ("platform", "arm", "representation"):
        t.number(name, None, positive=True)
    t.numbers("torque_limits", None, positive=True)
    t.string("on_torque_limit", "refuse", choices=TORQUE_LIMIT_POLICIES)
    t.string("qp_priority", "none", choices=QP_PRIORITIES)
    t.numbers("qp_weights", None, positive=True)


def _read_table_file(t: Table, base_dir: Path):
    """``(times, values)`` of a CSV table: first column t [s], one column per output; a header
    row of names is skipped."""
    name = t.string("file")
    path = (base_dir / name).resolve()
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except OSError as exc:
        raise t.error("file", f"cannot read the table: {exc.strerror} ({path})") from None
    try:
        float(rows[0][0])
    except (ValueError, IndexError):
        rows = rows[1:]  # a header
    try:
        table = np.array([[float(v) for v in r] for r in rows], dtype=float)
    except ValueError as exc:
        raise t.error("file", f"{path}: not a table of numbers ({exc})") from None
    if table.ndim != 2 or table.shape[1] < 2:
        raise t.error("file", f"{path}: needs a column t and one column per output")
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
        return
    if forms == ["file"]:
        times, values = _read_table_file(t, base_dir)
        t.resolved.pop("file")  # the resolved document holds the table itself
    else:
        times = np.asarray(t.numbers("times"))
        raw = t.raw("values")
        if not isinstance(raw, list) or len(raw) != len(times):
            raise t.error("values", f"needs one row per entry of times ({len(times)})")
        rows = [Table({"row": r}, f"{t.path('values')}[{i}]").numbers("row") for i, r in enumerate(raw)]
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
    t.string("method", "cvodes", choices=("cvodes", "rk4"))
    t.number("dt", 1e-3, positive=True)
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
