"""Command line: ``mm-casadi simulate | codegen | sweep | gallery | plan`` (also ``python -m
mm_casadi``), each on a scenario file (``--scenario``) where it runs one."""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .backends import backend_names

__all__ = ["main", "build_parser"]

DESCRIPTION = "Input-output decoupling control of the paper's mobile manipulator (an RTR arm on a unicycle)."
EPILOG = """\
'mm-casadi COMMAND --help' describes a command's options. Exit status: 0 done, 2 bad options
or a refused run (message on stderr), 3 a simulation stopped early by a singular configuration.
"""


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{what} must be a finite number > 0, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, "the value")


def _values(text: str, what: str = "a gain"):
    """``"100"`` or ``"100,50,20,10,5"`` -> float or list of floats, each finite and > 0."""
    values = [_number(v, what) for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def _gains(text: str):
    return _values(text, "a gain")


def _bounds(text: str):
    return _values(text, "a bound")


def _whole(text: str, what: str = "the resolution") -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be a whole number, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"{what} must be >= 2, got {value}")
    return value


def _resolution(text: str) -> int:
    return _whole(text, "the resolution")


def _intervals(text: str) -> int:
    return _whole(text, "the number of intervals")


def _output_directory(text: str) -> Path:
    """``--out``: a directory that exists or can be created, and that can be written to.

    Checked (and created) before any work starts, so a bad path costs no simulation.
    """
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):  # the only reliable test, also as root
            pass
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot write to directory {text!r}: "
                                         f"{exc.strerror or exc}") from None
    return path


def _scenario(args, keys: dict, given: dict | None = None):
    """The run of ``--scenario`` (default: the paper's), with the options given on the command
    line (``keys``: option dest -> (key path, option); ``given``: key path -> (value, option))
    overriding the file's values."""
    from .scenario_file import load_scenario

    given = dict(given or {}) | {key: (getattr(args, dest), option) for dest, (key, option) in keys.items()
                                 if getattr(args, dest) is not None}
    return load_scenario(args.scenario, {k: v for k, (v, _) in given.items()},
                         {k: option for k, (_, option) in given.items()})


def _check_steps(args, run) -> None:
    """The horizon must be a whole number of steps; the message names the options given, else
    the scenario's keys."""
    from .validation import as_steps

    t_final, dt = run.scenario.t_final, run.options["dt"]
    try:
        as_steps(t_final, dt)
    except ValueError:
        horizon = "--t-final" if args.t_final is not None else "run.t_final"
        step = "--dt" if args.dt is not None else "run.dt"
        raise ValueError(f"{horizon} ({t_final:g} s) must be a whole multiple of {step} ({dt:g} s)") from None


def _simulate(args) -> int:
    from . import plots
    from .results import strict_json

    run = _scenario(args, {"t_final": ("run.t_final", "--t-final"), "dt": ("run.dt", "--dt"),
                           "output_dt": ("run.output_dt", "--output-dt"), "kp": ("controller.Kp", "--kp"), "kd": ("controller.Kd", "--kd"),
                           "ki": ("controller.Ki", "--ki"), "method": ("run.method", "--method"),
                           "torque_scale": ("policy.torque_scale", "--torque-scale"),
                           "on_torque_limit": ("policy.on_torque_limit", "--on-torque-limit")},
                    ({"run.preflight": (False, "--no-preflight")} if args.no_preflight else {})
                    | ({"controller.type": ("startup", "--from-rest"), "initial.z": (None, "--from-rest")}
                       if args.from_rest else {}))
    _check_steps(args, run)
    scenario, result = run.scenario, run.simulate()
    out = args.out
    result.to_csv(out / "trajectory.csv")  # the data first: a figure that fails loses nothing
    run.write(out / "scenario.toml")
    summary = strict_json({"t_final": scenario.t_final} | run.summary(result)
                          | {"csv_columns": result.csv_header(),
                             "csv_units": result.csv_units(run.plant or scenario.robot)})
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    print(f"wrote {out}/trajectory.csv, scenario.toml, summary.json")
    figure_failure = None
    if not args.no_figures:
        try:
            saved = plots.save_figures(run.figures(result), out, args.dpi, args.format)
            print(f"wrote {out}/" + ", ".join(p.name for p in saved))
        except Exception as exc:  # noqa: BLE001 (any plotting failure: the data are already written)
            figure_failure = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            print(f"the figures failed ({figure_failure}); trajectory.csv and summary.json are complete",
                  file=sys.stderr)
    if args.animate:
        from .animation import animate

        frames = animate(result, run.plant or scenario.robot, out / f"animation.{args.animate}", args.fps,
                         scenario.controller.outputs.labels)
        print(f"wrote {out}/animation.{args.animate} ({frames} frames at {args.fps:g} fps)")
    units = result.output_units
    print("final |e|: " + ", ".join(f"{name} {v:.2e} {unit or '-'}" for name, v, unit in
                                    zip(result.output_labels, np.abs(result.e[-1]), units)))
    deviation = summary["max_deviation_from_closed_form"]
    unit = units[0] if len(set(units)) == 1 else "in each output's unit"
    print("max deviation from the closed form: "
          + ("not finite" if deviation is None else f"{deviation:.2e} {unit or '-'}"))
    if not result.completed:
        print(f"stopped early at t = {result.t[-1]:.6g} s of {scenario.t_final:g} s: "
              f"{result.event.message}", file=sys.stderr)
        return 3
    return 4 if figure_failure else 0


def _codegen(args) -> int:
    from .codegen import generate

    scenario = _scenario(args, {}).scenario
    generated = generate(scenario.controller, scenario.trajectory, args.out, parametric=args.parametric)
    print(f"wrote {', '.join(str(generated.directory / f) for f in generated.files)}")
    return 0


def _sweep(args) -> int:
    from . import plots
    from .regularity import sweep_joint_space, sweep_platform_frame

    run = _scenario(args, {"resolution": ("sweep.resolution", "--resolution"),
                           "platform_threshold": ("policy.platform", "--platform-threshold"),
                           "arm_threshold": ("policy.arm", "--arm-threshold")})
    outputs, (axes, grid) = run.scenario.controller.outputs, run.sweep_grids()
    common = dict(policy=run.scenario.controller.policy, progress=args.progress)
    joint = sweep_joint_space(outputs, axes, **common)
    plane = sweep_platform_frame(outputs, *grid, **common) if grid else None
    out = args.out
    np.savez_compressed(out / "sweep.npz", **joint.to_arrays(), **(plane.to_arrays("platform_") if plane else {}))
    drawn = len(axes) >= 2  # heat maps over the sweep's first two joints, for any robot
    saved = plots.save_figures(plots.sweep_figures(joint, plane), out, args.dpi, args.format) if drawn else []
    print(f"wrote {out / 'sweep.npz'}" + "".join(f", {p.name}" for p in saved)
          + f": regular fraction {joint.fraction_regular:.3f} of the joint grid"
          + (f", {plane.fraction_regular:.3f} of the reachable platform grid" if plane else "")
          + " (thresholds: " + ", ".join(f"{name} {value:g}" for name, value in joint.thresholds.items()) + ")")
    return 0


def _gallery(args) -> int:
    from . import plots
    from .gallery import gallery_scenarios

    runs = {name: (s, s.run()) for name, s in gallery_scenarios(args.t_final).items()}
    out = args.out
    saved = plots.save_figures(plots.gallery_figures(runs), out, args.dpi, args.format)
    rows = {}
    for name, (s, r) in runs.items():
        deviation = float(np.abs(r.e - s.closed_form(r)).max())
        rows[name] = {"completed": r.completed, "t_final": s.t_final, "t_reached": float(r.t[-1]),
                      "max_deviation_from_closed_form": deviation if math.isfinite(deviation) else None,
                      "outputs": list(s.controller.outputs.labels),
                      "conditions": {c.name: f"{c.meaning} [{c.unit or '-'}]" for c in s.controller.outputs.conditions}}
        print(f"{name:14s} {type(s.robot.platform).__name__:17s} {type(s.robot.arm).__name__:10s} "
              f"max |e - closed form| = {deviation:.1e} m")
    (out / "gallery.json").write_text(json.dumps(rows, indent=2, allow_nan=False))
    print(f"wrote {out}/" + ", ".join(p.name for p in saved) + ", gallery.json")
    return 0 if all(r.completed for _, r in runs.values()) else 3


def _figure_options(parser) -> None:
    from .plots import FORMATS

    parser.add_argument("--format", choices=FORMATS, default="png", help="figure file format (default: %(default)s)")
    parser.add_argument("--dpi", type=_positive, default=110,
                        help="resolution of PNG figures [dots per inch] (default: %(default)s)")


_SCENARIO_HELP = ("scenario file (TOML or JSON; default: the paper's, examples/paper.toml); options "
                  "given here override its values")


def _plan(args) -> int:
    from .optimize import DEMOS, plan_scenario, run_demo
    from .optimize.figures import plan_figure

    out = args.out
    status = 0
    options = {k: v for k, v in (("nodes", args.nodes), ("knots", args.knots)) if v is not None} | {"progress": True}
    if args.scenario is not None:
        if args.task is not None:
            raise ValueError("--task names a demonstration; with --scenario the scenario's own task is planned")
        scenario = _scenario(args, {"t_final": ("run.t_final", "--t-final")}).scenario
        name = Path(args.scenario).stem
        tasks = {name: lambda: plan_scenario(scenario, args.epsilon, name=name, **options)}
    else:
        if args.t_final is not None:
            raise ValueError("--t-final applies to --scenario (each demonstration has its own horizon)")
        chosen = DEMOS if args.task in (None, "all") else (args.task,)
        tasks = {n: (lambda n=n: run_demo(n, **options) if args.epsilon is None
                     else run_demo(n, epsilon=args.epsilon, **options)) for n in chosen}
    for k, (name, plan) in enumerate(tasks.items(), 1):
        print(f"{name} ({k}/{len(tasks)}): planning the free outputs and the start (IPOPT), then simulating "
              "the naive and the planned reference ...", flush=True)
        run = plan()
        t = run.planned.t[::10]
        yd, yd_dot, _ = run.plan.trajectory(t)
        ny = yd.shape[1]  # columns named as trajectory.csv names them
        labels = ",".join(["t"] + [f"yd{k + 1}" for k in range(ny)] + [f"yd_dot{k + 1}" for k in range(ny)])
        np.savetxt(out / f"plan_{name}.csv", np.column_stack([t, yd, yd_dot]), delimiter=",",
                   header=labels, comments="")
        p, outputs = run.planned, run.plan.outputs
        margins = outputs.margins(p.q)
        summary = {"task": name, "q0": run.plan.q0.tolist(), "z0": run.plan.z0.tolist(),
                   "cost": run.plan.cost, "epsilon": dict(zip(run.plan.margin_names, run.plan.epsilon.tolist())),
                   "planned_completed": p.completed,
                   **{f"planned_min_{c}_margin": float(np.abs(margins[c]).min()) for c in outputs.condition_names},
                   "planned_max_abs_error": float(np.abs(p.e).max()),
                   "planned_max_abs_u": np.abs(p.u).max(axis=0).tolist(),
                   "naive_event": None if run.naive.completed else run.naive.event.__dict__}
        (out / f"plan_{name}.json").write_text(json.dumps(summary, indent=2))
        plan_figure(run.task, outputs, run.naive, run.planned, run.plan.epsilon).savefig(out / f"plan_{name}.png", dpi=110)
        naive = "completes" if run.naive.completed else f"stops at {run.naive.event.time:.3g} s ({run.naive.event.condition})"
        lows = ", ".join(f"{c} {summary[f'planned_min_{c}_margin']:.3g}" for c in outputs.condition_names)
        print(f"{name}: naive {naive}; planned min margins {lows}, max |e| {summary['planned_max_abs_error']:.1e}"
              f" -> {out}/plan_{name}.csv, .json, .png")
        status = status if p.completed else 3
    return status


def build_parser() -> argparse.ArgumentParser:
    """The ``mm-casadi`` argument parser (every option's help states its default)."""
    import casadi

    from ._version import __version__

    parser = argparse.ArgumentParser(prog="mm-casadi", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"mm-casadi {__version__} (CasADi {casadi.__version__})")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")

    def command(name, run, summary, description, scenario=None):
        """A subcommand running ``run``, with its required ``--out DIR`` and, if it reads one,
        ``--scenario FILE`` (``scenario``: what else the file gives)."""
        parser = sub.add_parser(name, help=summary, description=description)
        parser.add_argument("--out", required=True, type=_output_directory, metavar="DIR",
                            help="output directory, created if missing (required)")
        if scenario is not None:
            parser.add_argument("--scenario", metavar="FILE", help=_SCENARIO_HELP + scenario)
        parser.set_defaults(run=run)
        return parser

    sim = command("simulate", _simulate, "run a scenario (default: the paper's Section 5): CSV, figures, summary",
                  "Simulate a scenario (default: the paper's, q(0) and y_d(t) of Section 5) under the "
                  "decoupling controller and write DIR/trajectory.csv, DIR/scenario.toml, "
                  "DIR/summary.json and Figs. 2-8.", "")
    sim.add_argument("--t-final", type=_positive, default=None, metavar="SECONDS",
                     help="horizon [s], a whole multiple of --dt (default: the scenario's; the paper's 10)")
    sim.add_argument("--kp", type=_gains, default=None, metavar="GAIN",
                     help="K_p [1/s^2]: one value, or one per output comma-separated (default: the "
                          "scenario's; the paper's 100)")
    sim.add_argument("--kd", type=_gains, default=None, metavar="GAIN",
                     help="K_d [1/s]: one value, or one per output comma-separated (default: the "
                          "scenario's; the paper's 100)")
    sim.add_argument("--ki", type=_gains, default=None, metavar="GAIN",
                     help="K_i [1/s^3]: integral action on every output error, 0 < K_i < K_d K_p (default: "
                          "the scenario's, none; 300 removes the 20 %% mass-mismatch offset of z_p)")
    sim.add_argument("--method", choices=backend_names(), default=None,
                     help="integrator, a registered backend: cvodes (variable-step BDF, tolerances 1e-12), "
                          "rk4 (fixed step --dt), or the law compiled to C: dop853, compiled_rk4 "
                          "(default: the scenario's; the paper's cvodes)")
    sim.add_argument("--dt", type=_positive, default=None, metavar="SECONDS",
                     help="sample time of the outputs and step of rk4 [s] (default: the scenario's; "
                          "the paper's 0.001)")
    sim.add_argument("--output-dt", type=_positive, default=None, metavar="SECONDS",
                     help="keep every SECONDS of output only, a multiple of --dt (the integrator still "
                          "steps --dt): long runs in the memory of their output (default: every --dt)")
    sim.add_argument("--torque-scale", type=_positive, default=None, metavar="FACTOR",
                     help="widen the actuator limits (the scenario's, or the robot's own from a URDF's "
                          "effort) by FACTOR (default: the scenario's, 1)")
    sim.add_argument("--on-torque-limit", choices=("refuse", "saturate", "qp"), default=None,
                     help="a torque beyond its limit stops the run (refuse), is clipped (saturate) or "
                          "the law's QP keeps the outputs' accelerations nearest (qp) (default: the "
                          "scenario's, refuse)")
    sim.add_argument("--from-rest", action="store_true",
                     help="start at rest (z = 0) under the hybrid start-up law (controller type \"startup\": "
                          "a car-like platform's start-up law, then the extended law with the scenario's gains)")
    sim.add_argument("--no-figures", action="store_true", help="skip the figures")
    sim.add_argument("--no-preflight", action="store_true",
                     help="skip the pre-flight of the task and of the closed-form transient")
    sim.add_argument("--animate", nargs="?", const="gif", choices=("gif", "mp4"),
                     help="also write DIR/animation.gif (or .mp4, needs ffmpeg): top and side views")
    sim.add_argument("--fps", type=_positive, default=20.0,
                     help="frames per second of simulated time (default: %(default)s)")
    _figure_options(sim)

    gen = command("codegen", _codegen, "write the C code of a scenario's controller",
                  "Write the generated C of the scenario's controller and its C API (for the paper's, "
                  "what codegen/ in the repository holds).", "; the model name from robot.name")
    gen.add_argument("--parametric", action="store_true",
                     help="payload and link masses as runtime parameters too (slower law)")

    swp = command("sweep", _sweep, "regularity margins over the workspace: sweep.npz and heat maps",
                  "Evaluate the regularity margins on a joint grid and a platform-frame grid (x_p, "
                  "y_p); write DIR/sweep.npz and, over the paper's joints, two heat maps.",
                  "; grids from its [sweep] table")
    swp.add_argument("--resolution", type=_resolution, default=None, metavar="N",
                     help="grid points per axis, >= 2 (default: the scenario's; the paper's 181)")
    swp.add_argument("--platform-threshold", type=_positive, default=None, metavar="METRES",
                     help="threshold of the platform margin [m from the wheel axle] (default: the "
                          "output map's, 0.02 for the paper's)")
    swp.add_argument("--arm-threshold", type=_positive, default=None, metavar="METRES",
                     help="threshold of the arm margin [m of lever arm] (default: the output map's, "
                          "0.01 for the paper's)")
    swp.add_argument("--progress", action="store_true", help="progress bar on stderr")
    _figure_options(swp)

    gal = command("gallery", _gallery, "run the gallery robots (other platforms and arms): figures, gallery.json",
                  "Simulate every robot of the gallery (other platforms and arms) and write their "
                  "error and posture figures and DIR/gallery.json.")
    gal.add_argument("--t-final", type=_positive, default=None, metavar="SECONDS",
                     help="every robot's horizon [s] (default: each its own, the paper's 10 s)")
    _figure_options(gal)

    pln = command("plan", _plan, "plan the free outputs and start of a scenario or the demonstration tasks (IPOPT)",
                  "Plan y2_d(t) and the start of a scenario's task (--scenario: its y1_d kept, its y2_d "
                  "the nominal) or of the demonstration tasks (backward segment, U-turn, the paper's run "
                  "on a = -0.2 m), and simulate the naive and the planned references: "
                  "DIR/plan_<task>.csv, .json, .png (<task>: the scenario file's name without suffix).",
                  "; plans its robot, outputs and controller")
    pln.add_argument("--task", choices=("all", "backward", "u_turn", "paper_a_minus"), default=None,
                     help="which demonstration, without --scenario (default: all)")
    pln.add_argument("--t-final", type=_positive, default=None, metavar="SECONDS",
                     help="horizon [s] of the scenario's task (default: the scenario's)")
    pln.add_argument("--epsilon", type=_bounds, default=None, metavar="BOUND",
                     help="lower bounds on the regularity margins, one value or one per condition "
                          "comma-separated, in the conditions' units (default: the scenario's thresholds; "
                          "for the demonstrations 0.03,0.15 m)")
    pln.add_argument("--nodes", type=_intervals, default=None, metavar="N",
                     help="collocation intervals of the plan, >= 2 (default: 40)")
    pln.add_argument("--knots", type=_intervals, default=None, metavar="N",
                     help="spline intervals of y2_d, >= 2 (default: 16)")
    return parser


def main(argv=None) -> int:
    """Entry point of the ``mm-casadi`` console script; returns the exit status (also for
    ``--help``, ``--version`` and options refused while parsing, after argparse's message)."""
    from .errors import MMCasadiError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)

    def show(message, category, *_, **__):  # a user reads the message, not our source lines
        print(f"mm-casadi {args.command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        try:
            return args.run(args)
        except (ValueError, MMCasadiError) as exc:
            print(f"mm-casadi {args.command}: error: {exc}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    raise SystemExit(main())
