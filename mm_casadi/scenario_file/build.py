"""A resolved scenario document made into the package's objects: robot, outputs, law, task, start, plant, run options."""
from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import (MMCasadiError, ScenarioFileError, SingularConfigurationError, SteeringLimitError,
                      UnreachableTargetError)
from ..margins import RegularityPolicy, first_singular
from ..model import MobileManipulator, build_model
from ..outputs import OutputSpec, mazur_outputs, output_map, yamamoto_yun_outputs
from ..parameters import RobotParameters
from ..registry import ARMS, LAWS, OUTPUT_PARTS, PLATFORMS
from ..regularity.ik import start_on_task
from ..results import SimulationResult
from ..scenario import Scenario
from ..urdf_robot import robot_from_urdf
from ..trajectories import DesiredTrajectory
from .expressions import ExpressionSyntaxError, parse_expression
from .schema import law_type, resolve_document
from .splines import spline_trajectory
from .writer import write_document

__all__ = ["ScenarioRun", "build_run"]


@contextlib.contextmanager
def _at(key: str):
    """Errors of the package's constructors, reported at the document's ``key``."""
    try:
        yield
    except ScenarioFileError:
        raise
    except (MMCasadiError, ValueError, TypeError) as exc:
        raise ScenarioFileError(key, str(exc)) from None


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """A scenario file made into objects: the experiment and how to run it.

    Attributes
    ----------
    scenario : Scenario
        Robot (the controller's model), controller, desired trajectory, ``q0``, ``z0``, horizon.
    plant : MobileManipulator or None
        The simulated robot when it differs from the model (``[plant]`` overrides), else None.
    options : dict
        Keyword arguments of :func:`~mm_casadi.simulate` (method, dt, tolerances, noise, seed, ...).
    document : dict
        The resolved document: every default filled in, the initial state explicit, files
        absolute and tables inline; :meth:`write` stores it so that it reproduces the run.
    source : str
        The file it was read from ("" for data).
    """

    scenario: Scenario
    plant: MobileManipulator | None
    options: dict
    document: dict
    source: str = ""

    def simulate(self) -> SimulationResult:
        """Run it (:meth:`Scenario.run` with :attr:`plant` and :attr:`options`).

        Raises
        ------
        ScenarioFileError
            The pre-flight check refuses the task (out of reach, singular or beyond the
            steering stop along ``trajectory``), at key ``trajectory``.
        """
        try:
            return self.scenario.run(self.plant, **self.options)
        except (SingularConfigurationError, UnreachableTargetError, SteeringLimitError) as exc:
            # the start was checked when the run was built: these come from the pre-flight check
            raise ScenarioFileError("trajectory", f"refused by the pre-flight check: {exc}", self.source) from None

    def closed_form(self, result: SimulationResult) -> np.ndarray:
        """The exact-model error dynamics along ``result`` (:meth:`Scenario.closed_form`)."""
        return self.scenario.closed_form(result)

    def summary(self, result: SimulationResult) -> dict:
        """:meth:`SimulationResult.summary` with this law's closed form, its gains, the SI units
        of its entries (``units``) and, for the paper's robot, its parameters (plain numbers, for
        ``summary.json``)."""
        controller = self.scenario.controller
        gains = {k: np.asarray(v).tolist() for k, v in controller.parameters.items()}
        params = self.scenario.robot.params
        return result.summary(closed_form=self.closed_form(result)) | gains | {
            "parameters": params.as_dict() if params is not None else None, "units": _summary_units(controller)}

    def figures(self, result: SimulationResult) -> dict:
        """The paper's figures of the run (:func:`~mm_casadi.plots.paper_figures`): an error plot
        per output against the law's own closed form (second order for the static law, third
        for the extended one), and the postures (Figs. 7–8)."""
        from .. import plots

        robot = self.plant or self.scenario.robot
        return plots.paper_figures(result, robot, closed_form=self.closed_form(result))

    def sweep_grids(self) -> tuple:
        """``(axes, plane)`` of the workspace sweeps: ``sweep.resolution`` points over each of
        ``sweep.joints`` (their limits, or [−π, π] / ±0.3 m when unlimited), and for a 3-joint arm
        the platform-frame grid ``(x_p, y_p, z_p)`` centred on the arm base, 1.1 × the summed
        link lengths at zero joints on each side (else None)."""
        robot, sweep = self.scenario.robot, self.document["sweep"]
        arm, n = robot.arm, sweep["resolution"]
        axes = {}
        for name in sweep["joints"]:
            k = arm.joint_names.index(name)
            lower, upper = arm.joint_limits[k]
            if not (np.isfinite(lower) and np.isfinite(upper)):
                lower, upper = (-np.pi, np.pi) if arm.joint_types[k] == "revolute" else (-0.3, 0.3)
            axes[name] = np.linspace(lower, upper, n)
        if len(arm.joint_names) != 3:
            return axes, None
        points = ca.Function("frames", [robot.q_r], [ca.horzcat(*[p for p, _ in arm.frames(robot.q_r).values()])])
        chain = np.asarray(points(np.zeros(3)), float)
        reach = 1.1 * np.linalg.norm(np.diff(chain, axis=1), axis=0).sum()
        x0, y0 = chain[0, 0], chain[1, 0]
        return axes, (np.linspace(x0 - reach, x0 + reach, n), np.linspace(y0 - reach, y0 + reach, n), sweep["plane_z"])

    def write(self, path) -> None:
        """Write the resolved document to ``path`` (TOML, or JSON for a ``.json`` name)."""
        write_document(self.document, path)


def _platform(d: dict):
    return PLATFORMS[d["type"]](**{k: v for k, v in d.items() if k != "type"})


def _arm(d: dict):
    return ARMS[d["type"]].build(d, None)


def _robot(name: str, platform: dict, arm: dict, gravity: float, key: str = "") -> MobileManipulator:
    with _at(f"{key}platform"):
        platform_obj = _platform(platform)
    with _at(f"{key}arm"):
        arm_obj = _arm(arm)
    params = None
    if platform["type"] == "unicycle" and platform["d"] == 0 and arm["type"] == "rtr":
        # the paper's robot: keep its parameter record (summaries list it)
        fields = {f.name for f in dataclasses.fields(RobotParameters)}
        params = RobotParameters(**{k: v for k, v in {**platform, **arm}.items() if k in fields}, g=gravity)
    with _at(key.rstrip(".") or "arm"):
        return build_model(name, platform_obj, arm_obj, gravity, params)


def _part(robot, d: dict):
    return OUTPUT_PARTS[d["type"]].build(d, robot)


def _outputs(robot, d: dict):
    if d.get("preset") == "mazur":
        return mazur_outputs(robot)
    if d.get("preset") == "yamamoto_yun":
        return yamamoto_yun_outputs(robot, d["q_r_ref"])
    parts = {}
    for key in ("y1", "y2"):
        parts[key] = []
        for i, part in enumerate(d[key]):
            try:
                parts[key].append(_part(robot, part))
            except ExpressionSyntaxError as exc:
                raise ScenarioFileError(f"outputs.{key}[{i}].expr", str(exc)) from None
    return output_map(robot, OutputSpec(d["name"], tuple(parts["y1"]), tuple(parts["y2"]), d.get("length", 1.0)))


def _summary_units(controller) -> dict:
    """SI units of the summary's entries: the outputs', the inputs', and the determinants' —
    ``det Φ_m`` and ``det Φ_r`` carry ``Π (unit of y_i) / Π (unit of z_j · s)`` over their
    blocks (the paper's robot: 1 and m^2), written as a power of metres (rad counts as 1)."""
    from ..codegen import _signals

    robot, s = controller.outputs.robot, _signals(controller)
    k, m = controller.outputs.n_platform_outputs, len(robot.platform.auxiliary_names)
    metres = lambda units: sum(u in ("m", "m/s") for u in units)  # noqa: E731
    power = lambda p: "1" if p == 0 else "m" if p == 1 else f"m^{p}"  # noqa: E731
    y, z = s["y"]["units"], s["z"]["units"]
    return {"t_reached": "s", "final_abs_error": y, "max_abs_error": y, "max_deviation_from_closed_form": "the outputs' (m or rad)",
            "min_abs_det_Phi_m": power(metres(y[:k]) - metres(z[:m])),
            "min_abs_det_Phi_r": power(metres(y[k:]) - metres(z[m:])),
            "heading_range": "rad", "max_abs_u": s["u"]["units"]}


def _trajectory(d: dict) -> DesiredTrajectory:
    if "y" in d:
        t = ca.SX.sym("t")
        orientation = None
        if "orientation" in d:
            entries = [parse_expression(str(e), {"t": t}) for e in d["orientation"]]
            orientation = ca.vertcat(*entries) if len(entries) == 4 else ca.reshape(ca.vertcat(*entries), 3, 3).T
        return DesiredTrajectory(t, ca.vertcat(*[parse_expression(str(e), {"t": t}) for e in d["y"]]), d["name"],
                                 orientation, d.get("orientation_row"))
    return spline_trajectory(d["times"], d["values"], d["name"], d["degree"])


def _vector(key: str, values, size: int, default=0.0) -> np.ndarray:
    if values is None:
        return np.full(size, default)
    if len(values) != size:
        raise ScenarioFileError(key, f"needs {size} entries, got {len(values)}")
    return np.asarray(values, dtype=float)


def _start(controller, trajectory, d: dict) -> np.ndarray:
    """``q0`` as given, or the platform at ``pose`` and the arm on ``y2_d(0)`` by Newton from ``arm_seed``."""
    robot = controller.robot
    if "q" in d:
        return _vector("initial.q", d["q"], robot.nq)
    pose = d["pose"]
    if not 1 <= len(pose) <= robot.n_platform:
        raise ScenarioFileError("initial.pose", f"needs 1 to {robot.n_platform} leading platform coordinates "
                                f"({', '.join(robot.q_names[:robot.n_platform])}), got {len(pose)}")
    _vector("initial.arm_seed", d["arm_seed"], robot.nq - robot.n_platform)
    head = list(pose[:3]) + [0.0] * (3 - min(3, len(pose)))
    with _at("initial.arm_seed"):
        q0 = start_on_task(controller.outputs, trajectory, head, d["arm_seed"])
    q0[:len(pose)] = pose
    return q0


def build_run(document: dict, source: str = "") -> ScenarioRun:
    """Make the objects of a resolved document (:func:`~mm_casadi.scenario_file.resolve_document`).

    The returned run's :attr:`ScenarioRun.document` is ``document`` with the initial state
    made explicit (``q``, ``z`` and, for the extended law, ``controller_state``).

    Raises
    ------
    ScenarioFileError
        A robot, output choice, law or start that the package refuses, at its key (a start
        whose margins are below their thresholds: ``initial.q``).
    """
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in document.items()}
    name, gravity = doc["robot"]["name"], doc["robot"]["gravity"]
    if "urdf" in doc["robot"]:
        r = doc["robot"]
        with _at("robot"):
            robot = robot_from_urdf(r["urdf"], r["platform"], r["wheels"], r["tip_link"], r.get("base_link"),
                                    r["locked"], name, r.get("casters"), gravity, r.get("steering"),
                                    **r["platform_overrides"])
    else:
        robot = _robot(name, doc["platform"], doc["arm"], gravity)
    with _at("outputs"):
        outputs = _outputs(robot, doc["outputs"])
    pd, cd = doc["policy"], doc["controller"]
    limits = pd.get("torque_limits")
    if limits is not None and len(limits) != robot.nz:
        raise ScenarioFileError("policy.torque_limits", f"needs {robot.nz} values, one per actuator "
                                f"({', '.join(robot.u_names)}), got {len(limits)}")
    with _at("policy"):
        options = dict(platform=pd.get("platform"), arm=pd.get("arm"), representation=pd.get("representation"),
                       qp_priority=pd["qp_priority"], qp_solve=pd["qp_solve"], by_condition=pd.get("thresholds", {}),
                       qp_weights=None if pd.get("qp_weights") is None else tuple(pd["qp_weights"]))
        if limits is None:  # the robot's own (a URDF's effort), widened by torque_scale
            policy = RegularityPolicy.for_robot(robot, pd["torque_scale"], pd["on_torque_limit"], **options)
        else:
            policy = RegularityPolicy(torque_limits=tuple(np.asarray(limits) * pd["torque_scale"]),
                                      on_torque_limit=pd["on_torque_limit"], **options)
    law = LAWS[law_type(cd)]
    for gain in law.parameter_names + tuple(key for key, _ in law.scenario_options):
        if isinstance(cd.get(gain), list) and len(cd[gain]) != outputs.ny:
            raise ScenarioFileError(f"controller.{gain}", f"needs 1 or {outputs.ny} values (one per output "
                                    f"{', '.join(outputs.labels)}), got {len(cd[gain])}")
    with _at("controller"):
        try:
            controller = law(robot, outputs, *(cd[n] for n in law.parameter_names), policy=policy,
                             **{kw: cd[key] for key, kw in law.scenario_options if key in cd})
        except ValueError as exc:
            name = next((n for n, _ in policy.by_condition if f"threshold for {n!r}, not a condition" in str(exc)), None)
            if name is None:
                raise
            raise ScenarioFileError(f"policy.thresholds.{name}", str(exc)) from None
    td = doc["trajectory"]
    with _at("trajectory"):
        trajectory = _trajectory(td)
    if trajectory.ny != outputs.ny:
        raise ScenarioFileError("trajectory.y" if "y" in td else "trajectory.values",
                                f"needs {outputs.ny} entries, one per output ({', '.join(outputs.labels)}), "
                                f"got {trajectory.ny}")
    q0 = _start(controller, trajectory, doc["initial"])
    z0 = _vector("initial.z", doc["initial"].get("z"), robot.nz)
    n_state = controller.n_state
    state0 = _vector("initial.controller_state", doc["initial"].get("controller_state"), n_state)
    first = controller.mode_law(controller.modes[0], trajectory, q0)[0]  # a hybrid law starts in its first mode
    start = np.asarray(first.outputs.functions["conditions"](q0, z0), float).ravel()
    hit = first_singular(start, first.thresholds)
    if hit is not None:
        error = first.singular_error(hit[1], float(start[hit[1]]), 0.0)
        raise ScenarioFileError("initial.z" if error.condition == "speed" else "initial.q",
                                f"the start is singular: {error}")
    doc["initial"] = {"q": q0.tolist(), "z": z0.tolist(), **({"controller_state": state0.tolist()} if n_state else {})}

    plant_doc, plant = doc["plant"], None
    if plant_doc and "urdf" in doc["robot"]:
        raise ScenarioFileError("plant", "a plant other than the model is not supported with robot.urdf yet")
    if plant_doc:
        plant = _robot(name, plant_doc.get("platform", doc["platform"]), plant_doc.get("arm", doc["arm"]),
                       plant_doc.get("gravity", gravity), key="plant.")
        if (plant.nq, plant.nz) != (robot.nq, robot.nz):
            raise ScenarioFileError("plant", "the plant must have the model's coordinates and inputs")
    rd = doc["run"]
    noise = rd["noise_std"]
    if isinstance(noise, list) and len(noise) != robot.nq + robot.nz:
        raise ScenarioFileError("run.noise_std", f"needs 1 or {robot.nq + robot.nz} values (q then z), got {len(noise)}")
    options = dict(method=rd["method"], dt=rd["dt"], rtol=rd["rtol"], atol=rd["atol"], chunk=rd["chunk"],
                   preflight=rd["preflight"], seed=rd["seed"],
                   noise_std=noise if np.any(np.asarray(noise) > 0) else None,
                   control_period=rd.get("control_period"), delay=rd["delay"], predictor=rd.get("predictor"),
                   output_dt=rd.get("output_dt"))
    if n_state:
        options["state0"] = state0
    joints = doc["sweep"].get("joints") or [robot.arm.joint_names[0], robot.arm.joint_names[-1]]
    for joint in joints:
        if joint not in robot.arm.joint_names:
            raise ScenarioFileError("sweep.joints", f"unknown joint {joint!r} (joints: {', '.join(robot.arm.joint_names)})")
    doc["sweep"] = {**doc["sweep"], "joints": list(dict.fromkeys(joints))}
    doc["policy"] = {**pd, **{c.name: float(v) for c, v in zip(controller.outputs.conditions, controller.thresholds)
                              if c.name in ("platform", "arm", "representation")}}
    scenario = Scenario(robot, controller, trajectory, q0, z0, rd["t_final"])
    # read once more: the completed document in the reader's order, as a file of it reads back
    return ScenarioRun(scenario, plant, options, resolve_document(doc), source)
