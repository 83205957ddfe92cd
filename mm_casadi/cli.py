"""Command line: ``mm-casadi simulate | codegen | sweep`` (each on a scenario file, ``--scenario``)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["main"]


def _gains(text: str):
    """``"100"`` or ``"100,50,20,10,5"`` -> float or list of floats."""
    values = [float(v) for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def _scenario(args, keys: dict, given: dict | None = None):
    """The run of ``--scenario`` (default: the paper's), with the options given on the command
    line (``keys``: option dest -> (key path, option); ``given``: key path -> (value, option))
    overriding the file's values."""
    from .scenario_file import load_scenario

    given = dict(given or {}) | {key: (getattr(args, dest), option) for dest, (key, option) in keys.items()
                                 if getattr(args, dest) is not None}
    return load_scenario(args.scenario, {k: v for k, (v, _) in given.items()},
                         {k: option for k, (_, option) in given.items()})


def _simulate(args) -> int:
    from . import plots

    if args.animate and not (np.isfinite(args.fps) and args.fps > 0):
        raise ValueError(f"--fps must be a frame rate > 0, got {args.fps}")
    run = _scenario(args, {"t_final": ("run.t_final", "--t-final"), "dt": ("run.dt", "--dt"),
                           "kp": ("controller.Kp", "--kp"), "kd": ("controller.Kd", "--kd"),
                           "method": ("run.method", "--method")},
                    {"run.preflight": (False, "--no-preflight")} if args.no_preflight else {})
    scenario, result = run.scenario, run.simulate()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "trajectory.csv")
    run.write(out / "scenario.toml")
    saved = [] if args.no_figures else plots.save_figures(run.figures(result), out)
    summary = run.summary(result)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {out}/trajectory.csv, scenario.toml, summary.json" + "".join(f", {p.name}" for p in saved))
    if args.animate:
        from .animation import animate

        frames = animate(result, run.plant or scenario.robot, out / f"animation.{args.animate}", args.fps,
                         scenario.controller.outputs.labels)
        print(f"wrote {out}/animation.{args.animate} ({frames} frames at {args.fps:g} fps)")
    print("final |e| per output [m]: " + ", ".join(f"{v:.2e}" for v in summary["final_abs_error"]))
    print(f"max deviation from the closed form: {summary['max_deviation_from_closed_form']:.2e} m")
    if not result.completed:
        print(f"stopped early: {result.event.message}", file=sys.stderr)
        return 3
    return 0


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
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "sweep.npz", **joint.to_arrays(), **(plane.to_arrays("platform_") if plane else {}))
    drawn = {"theta1", "theta3"} <= set(axes)  # the heat maps are drawn over the paper's joints
    if drawn:
        plots.save_figures(plots.sweep_figures(joint, plane), out)
    print(f"wrote {out / 'sweep.npz'}" + (", sweep_joint.png" if drawn else "")
          + (", sweep_platform.png" if plane and drawn else "")
          + f": regular fraction {joint.fraction_regular:.3f} of the joint grid"
          + (f", {plane.fraction_regular:.3f} of the reachable platform grid" if plane else "")
          + f" (thresholds {joint.thresholds})")
    return 0


def _gallery(args) -> int:
    from . import plots
    from .gallery import gallery_scenarios

    runs = {name: (s, s.run()) for name, s in gallery_scenarios().items()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plots.save_figures(plots.gallery_figures(runs), out)
    rows = {}
    for name, (s, r) in runs.items():
        deviation = float(np.abs(r.e - r.closed_form(s.controller.Kp, s.controller.Kd)).max())
        rows[name] = {"completed": r.completed, "max_deviation_from_closed_form": deviation,
                      "outputs": list(s.controller.outputs.labels),
                      "conditions": {c.name: f"{c.meaning} [{c.unit or '-'}]" for c in s.controller.outputs.conditions}}
        print(f"{name:14s} {type(s.robot.platform).__name__:17s} {type(s.robot.arm).__name__:10s} "
              f"max |e - closed form| = {deviation:.1e} m")
    (out / "gallery.json").write_text(json.dumps(rows, indent=2))
    print(f"wrote {out}/gallery_errors.png, gallery_postures.png, gallery.json")
    return 0 if all(r.completed for _, r in runs.values()) else 3


_SCENARIO_HELP = ("scenario file (TOML or JSON; default: the paper's, examples/paper.toml); options "
                  "given here override its values")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mm-casadi", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run the paper's Section 5 scenario, write CSV, figures, summary")
    sim.add_argument("--out", required=True, help="output directory")
    sim.add_argument("--scenario", help=_SCENARIO_HELP)
    sim.add_argument("--t-final", type=float, default=None, help="horizon [s] (default 10)")
    sim.add_argument("--kp", type=_gains, default=None, help="K_p, one value or five comma-separated")
    sim.add_argument("--kd", type=_gains, default=None, help="K_d, one value or five comma-separated")
    sim.add_argument("--method", choices=("cvodes", "rk4"), default=None)
    sim.add_argument("--dt", type=float, default=None, help="sample time and RK4 step [s]")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument("--no-preflight", action="store_true",
                     help="skip the pre-flight of the task and of the closed-form transient")
    sim.add_argument("--animate", nargs="?", const="gif", choices=("gif", "mp4"),
                     help="also write DIR/animation.gif (or .mp4, needs ffmpeg): top and side views")
    sim.add_argument("--fps", type=float, default=20.0, help="frames per second of simulated time (default 20)")
    sim.set_defaults(run=_simulate)
    gen = sub.add_parser("codegen", help="write the C code of the paper's controller")
    gen.add_argument("--out", required=True, help="output directory (codegen/ in the repository)")
    gen.add_argument("--scenario", help=_SCENARIO_HELP + "; the model name from robot.name")
    gen.add_argument("--parametric", action="store_true",
                     help="payload and link masses as runtime parameters too (slower law)")
    gen.set_defaults(run=_codegen)
    swp = sub.add_parser("sweep", help="regularity margins over the workspace: sweep.npz and heat maps")
    swp.add_argument("--out", required=True, help="output directory")
    swp.add_argument("--scenario", help=_SCENARIO_HELP + "; grids from its [sweep] table")
    swp.add_argument("--resolution", type=int, default=None, help="grid points per axis (default 181)")
    swp.add_argument("--platform-threshold", type=float, default=None,
                     help="threshold of the platform margin [m from the wheel axle] (default 0.02)")
    swp.add_argument("--arm-threshold", type=float, default=None,
                     help="threshold of the arm margin [m of lever arm] (default 0.01)")
    swp.add_argument("--progress", action="store_true", help="progress bar on stderr")
    swp.set_defaults(run=_sweep)
    gal = sub.add_parser("gallery", help="run the gallery robots (other platforms and arms): figures, gallery.json")
    gal.add_argument("--out", required=True, help="output directory")
    gal.set_defaults(run=_gallery)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``mm-casadi`` console script; returns the exit status."""
    from .errors import MMCasadiError

    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, MMCasadiError) as exc:
        print(f"mm-casadi {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
