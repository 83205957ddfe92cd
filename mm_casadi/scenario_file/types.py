"""The scenario-file types of arms and output parts: for each, how its table is read and what it builds, in one entry.

Registered in :data:`mm_casadi.registry.ARMS` and :data:`mm_casadi.registry.OUTPUT_PARTS`; the
schema (:mod:`.schema`) calls ``read`` on the table of each ``type``, the builder (:mod:`.build`)
``build`` on its resolved dictionary. A new arm route or output part is one entry here.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import casadi as ca

from ..arms import RTRArm, SerialArm
from ..outputs import Expression, Heading, JointCoordinates, PlatformPoint, ToolAngle, ToolOrientation, WorldPoint
from ..parameters import RobotParameters
from ..registry import ARMS, OUTPUT_PARTS
from .expressions import parse_expression
from .reader import Table

__all__ = ["TableType"]


@dataclass(frozen=True)
class TableType:
    """One ``type`` of a scenario table: ``read(table, base_dir)`` checks it and fills its
    defaults; ``build(resolved, robot)`` makes the object (``robot``: what an output part is
    built on, None for an arm)."""

    read: Callable
    build: Callable


def _vector3(t: Table, name):
    return t.numbers(name, [0.0, 0.0, 0.0], size=3)


# --- arms ------------------------------------------------------------------------------------

def _read_rtr(t: Table, base_dir: Path):
    P = RobotParameters()
    for f in dataclasses.fields(RTRArm):
        if hasattr(P, f.name):  # the geometry and masses (limits: [policy] torque_limits)
            t.number(f.name, getattr(P, f.name))


def _read_mount(t: Table):
    _vector3(t, "mount")
    _vector3(t, "mount_rpy")


def _read_dh(t: Table, base_dir: Path):
    _read_mount(t)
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


def locked_joints(t: Table, name="locked"):
    """``{joint: value}`` [rad or m] of locked joints (values may be constant expressions)."""
    table = t.raw(name, {})
    if not isinstance(table, dict):
        raise t.error(name, f"must be a table of joint = value, got {table!r}")
    locked = Table(table, t.path(name))
    t.keep(name, {joint: locked.number(joint) for joint in table})


def _read_urdf(t: Table, base_dir: Path):
    _read_mount(t)
    file = t.string("file")
    path = (base_dir / file).resolve()
    if not path.is_file():
        raise t.error("file", f"no URDF file {str(path)!r}")
    t.keep("file", str(path))
    t.string("base_link", None)
    t.string("tip_link", None)
    locked_joints(t)


ARMS.register("rtr", TableType(_read_rtr, lambda d, robot=None: RTRArm(**{f.name: d[f.name] for f in dataclasses.fields(RTRArm) if f.name in d})))
ARMS.register("dh", TableType(_read_dh, lambda d, robot=None: SerialArm.from_dh(
    d["joints"], mount=d["mount"], mount_rpy=d["mount_rpy"], tool=d["tool"])))
ARMS.register("urdf", TableType(_read_urdf, lambda d, robot=None: SerialArm.from_urdf(
    d["file"], base_link=d.get("base_link"), tip_link=d.get("tip_link"), mount=d["mount"], mount_rpy=d["mount_rpy"],
    locked=d.get("locked"))))


# --- output parts ----------------------------------------------------------------------------

def _read_point(axes: str):
    def read(t: Table, base_dir=None):
        t.string("frame", "tool")
        _vector3(t, "offset")
        t.string("axes", axes)
        t.string("name", "")
    return read


def _read_tool_angle(t: Table, base_dir=None):
    t.string("angle", "yaw", choices=("yaw", "pitch", "roll"))
    t.string("frame", "tool")
    t.string("relative_to", "platform", choices=("platform", "world"))


def _read_tool_orientation(t: Table, base_dir=None):
    t.string("frame", "tool")
    t.string("relative_to", "platform", choices=("platform", "world"))
    t.string("representation", "rpy", choices=("rpy", "error"))


def _read_expression(t: Table, base_dir=None):
    t.strings("expr")
    t.strings("labels")
    if len(t.data["expr"]) != len(t.data["labels"]):
        raise t.error("labels", f"needs one label per entry of expr ({len(t.data['expr'])})")


def _build_expression(d: dict, robot):
    def expressions(on):  # of the coordinates of the robot it is built on (the model or a plant)
        symbols = dict(zip(on.q_names, ca.vertsplit(on.q)))
        return ca.vertcat(*[parse_expression(e, symbols) for e in d["expr"]])

    expressions(robot)  # refuse a bad expression here, naming its key
    return Expression(expressions, tuple(d["labels"]))


OUTPUT_PARTS.register("world_point", TableType(_read_point("XY"), lambda d, robot: WorldPoint(
    d["frame"], tuple(d["offset"]), d["axes"], d["name"])))
OUTPUT_PARTS.register("platform_point", TableType(_read_point("xyz"), lambda d, robot: PlatformPoint(
    d["frame"], tuple(d["offset"]), d["axes"], d["name"])))
OUTPUT_PARTS.register("heading", TableType(lambda t, base_dir=None: None, lambda d, robot: Heading()))
OUTPUT_PARTS.register("tool_angle", TableType(_read_tool_angle, lambda d, robot: ToolAngle(
    d["angle"], d["frame"], d["relative_to"])))
OUTPUT_PARTS.register("tool_orientation", TableType(_read_tool_orientation, lambda d, robot: ToolOrientation(
    d["frame"], d["relative_to"], d["representation"])))
OUTPUT_PARTS.register("joint_coordinates", TableType(lambda t, base_dir=None: t.strings("names", None),
                                                     lambda d, robot: JointCoordinates(
                                                         tuple(d["names"]) if "names" in d else None)))
OUTPUT_PARTS.register("expression", TableType(_read_expression, _build_expression))
