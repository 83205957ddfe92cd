"""Command line: ``mm-casadi simulate | codegen | sweep`` (also ``python -m mm_casadi``)."""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

__all__ = ["main", "build_parser"]

DESCRIPTION = "Input-output decoupling control of the paper's mobile manipulator (an RTR arm on a unicycle)."
EPILOG = """\
'mm-casadi COMMAND --help' describes a command's options. Exit status: 0 done, 2 bad options
or a refused run (message on stderr), 3 a simulation stopped early by a singular configuration.
"""


class CommandLineError(Exception):
    """A bad option value, reported as ``mm-casadi <command>: error: ...`` with exit status 2."""


def _number(text: str, what: str, positive: bool = True) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise argparse.ArgumentTypeError(f"{what} must be a finite number > 0, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, "the value")


def _gains(text: str):
    """``"100"`` or ``"100,50,20,10,5"`` -> float or list of floats, each finite and > 0."""
    values = [_number(v, "a gain") for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def _resolution(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"the resolution must be a whole number, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"the resolution must be >= 2, got {value}")
    return value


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


def _steps(args) -> None:
    """``--t-final`` must be a whole number of ``--dt`` steps."""
    from .validation import as_steps

    try:
        as_steps(args.t_final, args.dt)
    except ValueError:
        raise CommandLineError(f"--t-final ({args.t_final:g} s) must be a whole multiple of "
                               f"--dt ({args.dt:g} s)") from None


def _gain_counts(args, n_outputs: int) -> None:
    for option, value in (("--kp", args.kp), ("--kd", args.kd)):
        if np.ndim(value) and len(value) != n_outputs:
            raise CommandLineError(f"{option} takes one gain or {n_outputs} comma-separated gains "
                                   f"(one per output), got {len(value)}")


def _simulate(args) -> int:
    from . import plots
    from .paper import paper_scenario
    from .trajectories import paper_trajectory

    _steps(args)
    _gain_counts(args, paper_trajectory().ny)
    scenario = paper_scenario(Kp=args.kp, Kd=args.kd, t_final=args.t_final)
    result = scenario.run(method=args.method, dt=args.dt, preflight=not args.no_preflight)
    out = args.out
    result.to_csv(out / "trajectory.csv")
    figures = "" if args.no_figures else f", fig2.{args.format} … fig8.{args.format}"
    if not args.no_figures:
        plots.save_figures(plots.paper_figures(result, scenario.robot), out, args.dpi, args.format)
    summary = {"t_final": scenario.t_final} | result.summary() | {
        "Kp": scenario.controller.Kp.tolist(), "Kd": scenario.controller.Kd.tolist(),
        "csv_columns": result.csv_header(), "parameters": scenario.robot.params.as_dict()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    print(f"wrote {out}/trajectory.csv, summary.json{figures}")
    print("final |e| [m]: " + ", ".join(f"{name} {v:.2e}" for name, v in
                                        zip(result.output_labels, np.abs(result.e[-1]))))
    deviation = summary["max_deviation_from_closed_form"]
    print("max deviation from the closed form: "
          + ("not finite" if deviation is None else f"{deviation:.2e} m"))
    if not result.completed:
        print(f"stopped early at t = {result.t[-1]:.6g} s of {scenario.t_final:g} s: "
              f"{result.event.message}", file=sys.stderr)
        return 3
    return 0


def _codegen(args) -> int:
    from .codegen import generate
    from .paper import paper_scenario

    scenario = paper_scenario()
    generated = generate(scenario.controller, scenario.trajectory, args.out, parametric=args.parametric)
    print(f"wrote {', '.join(str(generated.directory / f) for f in generated.files)}")
    return 0


def _sweep(args) -> int:
    from . import plots
    from .margins import RegularityPolicy
    from .outputs import mazur_outputs
    from .paper import paper_robot
    from .regularity import sweep_joint_space, sweep_platform_frame

    robot = paper_robot()
    outputs, P = mazur_outputs(robot), robot.params
    n, reach = args.resolution, 1.1 * (P.l2 + P.l3)
    angles = np.linspace(-np.pi, np.pi, n)
    xs, ys = np.linspace(P.a - reach, P.a + reach, n), np.linspace(-reach, reach, n)
    common = dict(policy=RegularityPolicy(platform=args.platform_threshold, arm=args.arm_threshold),
                  progress=args.progress)
    joint = sweep_joint_space(outputs, {"theta1": angles, "theta3": angles}, **common)
    plane = sweep_platform_frame(outputs, xs, ys, 0.0, **common)
    out = args.out
    np.savez_compressed(out / "sweep.npz", **joint.to_arrays(), **plane.to_arrays("platform_"))
    plots.save_figures(plots.sweep_figures(joint, plane), out, args.dpi, args.format)
    print(f"wrote {out / 'sweep.npz'}, sweep_joint.{args.format}, sweep_platform.{args.format}: "
          f"regular fraction {joint.fraction_regular:.3f} of the joint grid, "
          f"{plane.fraction_regular:.3f} of the reachable platform grid (thresholds: "
          + ", ".join(f"{name} {value:g}" for name, value in joint.thresholds.items()) + ")")
    return 0


def _gallery(args) -> int:
    from . import plots
    from .gallery import gallery_scenarios

    runs = {name: (s, s.run()) for name, s in gallery_scenarios().items()}
    out = args.out
    plots.save_figures(plots.gallery_figures(runs), out, args.dpi, args.format)
    rows = {}
    for name, (s, r) in runs.items():
        deviation = float(np.abs(r.e - r.closed_form(s.controller.Kp, s.controller.Kd)).max())
        rows[name] = {"completed": r.completed,
                      "max_deviation_from_closed_form": deviation if math.isfinite(deviation) else None,
                      "outputs": list(s.controller.outputs.labels),
                      "conditions": {c.name: f"{c.meaning} [{c.unit or '-'}]" for c in s.controller.outputs.conditions}}
        print(f"{name:14s} {type(s.robot.platform).__name__:17s} {type(s.robot.arm).__name__:10s} "
              f"max |e - closed form| = {deviation:.1e} m")
    (out / "gallery.json").write_text(json.dumps(rows, indent=2, allow_nan=False))
    print(f"wrote {out}/gallery_errors.{args.format}, gallery_postures.{args.format}, gallery.json")
    return 0 if all(r.completed for _, r in runs.values()) else 3


def _figure_options(parser) -> None:
    from .plots import FORMATS

    parser.add_argument("--format", choices=FORMATS, default="png", help="figure file format (default: %(default)s)")
    parser.add_argument("--dpi", type=_positive, default=110,
                        help="resolution of PNG figures [dots per inch] (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The ``mm-casadi`` argument parser (every option's help states its default)."""
    import casadi

    from . import __version__

    parser = argparse.ArgumentParser(prog="mm-casadi", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"mm-casadi {__version__} (CasADi {casadi.__version__})")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")

    def command(name, run, summary, description):
        """A subcommand running ``run``, with its required ``--out DIR``."""
        parser = sub.add_parser(name, help=summary, description=description)
        parser.add_argument("--out", required=True, type=_output_directory, metavar="DIR",
                            help="output directory, created if missing (required)")
        parser.set_defaults(run=run)
        return parser

    sim = command("simulate", _simulate, "run the paper's Section 5 scenario, write CSV, figures, summary",
                  "Simulate the paper's scenario (q(0), y_d(t) of Section 5) under the decoupling "
                  "controller and write DIR/trajectory.csv, DIR/summary.json and Figs. 2-8.")
    sim.add_argument("--t-final", type=_positive, default=10.0, metavar="SECONDS",
                     help="horizon [s], a whole multiple of --dt (default: %(default)s)")
    sim.add_argument("--kp", type=_gains, default=100.0, metavar="GAIN",
                     help="K_p [1/s^2]: one value, or five comma-separated, one per output (default: %(default)s)")
    sim.add_argument("--kd", type=_gains, default=100.0, metavar="GAIN",
                     help="K_d [1/s]: one value, or five comma-separated (default: %(default)s)")
    sim.add_argument("--method", choices=("cvodes", "rk4"), default="cvodes",
                     help="integrator: cvodes (variable-step BDF, tolerances 1e-12) or rk4 (fixed "
                          "step --dt) (default: %(default)s)")
    sim.add_argument("--dt", type=_positive, default=1e-3, metavar="SECONDS",
                     help="sample time of the outputs and step of rk4 [s] (default: %(default)s)")
    sim.add_argument("--no-figures", action="store_true", help="skip the figures")
    sim.add_argument("--no-preflight", action="store_true",
                     help="skip the pre-flight of the task and of the closed-form transient")
    _figure_options(sim)

    gen = command("codegen", _codegen, "write the C code of the paper's controller",
                  "Write the generated C of the paper's controller and its C API (what codegen/ in "
                  "the repository holds).")
    gen.add_argument("--parametric", action="store_true",
                     help="payload and link masses as runtime parameters too (slower law)")

    swp = command("sweep", _sweep, "regularity margins over the workspace: sweep.npz and heat maps",
                  "Evaluate the regularity margins on a joint grid (theta1, theta3) and a "
                  "platform-frame grid (x_p, y_p); write DIR/sweep.npz and two heat maps.")
    swp.add_argument("--resolution", type=_resolution, default=181, metavar="N",
                     help="grid points per axis, >= 2 (default: %(default)s)")
    swp.add_argument("--platform-threshold", type=_positive, default=None, metavar="METRES",
                     help="threshold of the platform margin [m from the wheel axle] (default: the "
                          "output map's, 0.02)")
    swp.add_argument("--arm-threshold", type=_positive, default=None, metavar="METRES",
                     help="threshold of the arm margin [m of lever arm] (default: the output map's, 0.01)")
    swp.add_argument("--progress", action="store_true", help="progress bar on stderr")
    _figure_options(swp)

    gal = command("gallery", _gallery, "run the gallery robots (other platforms and arms): figures, gallery.json",
                  "Simulate every robot of the gallery (other platforms and arms) and write their "
                  "error and posture figures and DIR/gallery.json.")
    _figure_options(gal)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``mm-casadi`` console script; returns the exit status."""
    from .errors import MMCasadiError

    args = build_parser().parse_args(argv)

    def show(message, category, *_, **__):  # a user reads the message, not our source lines
        print(f"mm-casadi {args.command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        try:
            return args.run(args)
        except (CommandLineError, ValueError, MMCasadiError) as exc:
            print(f"mm-casadi {args.command}: error: {exc}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    raise SystemExit(main())
