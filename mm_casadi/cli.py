"""Command line: ``mm-casadi simulate | codegen | sweep | plan``."""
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


def _simulate(args) -> int:
    from . import plots
    from .paper import paper_scenario

    scenario = paper_scenario(Kp=args.kp, Kd=args.kd, t_final=args.t_final)
    result = scenario.run(method=args.method, dt=args.dt, preflight=not args.no_preflight)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "trajectory.csv")
    Kp, Kd = scenario.controller.Kp, scenario.controller.Kd
    if not args.no_figures:
        plots.save_figures(plots.paper_figures(result, scenario.robot, Kp, Kd), out)
    summary = result.summary(Kp, Kd) | {"Kp": Kp.tolist(), "Kd": Kd.tolist(),
                                        "parameters": scenario.robot.params.as_dict()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {out}/trajectory.csv, summary.json" + ("" if args.no_figures else ", fig2.png … fig8.png"))
    print("final |e| per output [m]: " + ", ".join(f"{v:.2e}" for v in summary["final_abs_error"]))
    print(f"max deviation from the closed form: {summary['max_deviation_from_closed_form']:.2e} m")
    if not result.completed:
        print(f"stopped early: {result.event.message}", file=sys.stderr)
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

    if args.resolution < 2:
        raise ValueError(f"--resolution must be >= 2, got {args.resolution}")
    robot = paper_robot()
    outputs, P = mazur_outputs(robot), robot.params
    n, reach = args.resolution, 1.1 * (P.l2 + P.l3)
    angles = np.linspace(-np.pi, np.pi, n)
    xs, ys = np.linspace(P.a - reach, P.a + reach, n), np.linspace(-reach, reach, n)
    common = dict(policy=RegularityPolicy(platform=args.platform_threshold, arm=args.arm_threshold),
                  progress=args.progress)
    joint = sweep_joint_space(outputs, {"theta1": angles, "theta3": angles}, **common)
    plane = sweep_platform_frame(outputs, xs, ys, 0.0, **common)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "sweep.npz", **joint.to_arrays(), **plane.to_arrays("platform_"))
    plots.save_figures(plots.sweep_figures(joint, plane), out)
    print(f"wrote {out / 'sweep.npz'}, sweep_joint.png, sweep_platform.png: regular fraction "
          f"{joint.fraction_regular:.3f} of the joint grid, {plane.fraction_regular:.3f} of the "
          f"reachable platform grid (thresholds {joint.thresholds})")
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


def _plan(args) -> int:
    from .optimize import DEMOS, run_demo
    from .optimize.figures import plan_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    status = 0
    for name in DEMOS if args.task == "all" else (args.task,):
        run = run_demo(name)
        t = run.planned.t[::10]
        yd, yd_dot, _ = run.plan.trajectory(t)
        labels = ",".join(["t"] + [f"yd_{k}" for k in range(yd.shape[1])] + [f"yd_dot_{k}" for k in range(yd.shape[1])])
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
    parser = argparse.ArgumentParser(prog="mm-casadi", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run the paper's Section 5 scenario, write CSV, figures, summary")
    sim.add_argument("--out", required=True, help="output directory")
    sim.add_argument("--t-final", type=float, default=10.0, help="horizon [s] (default 10)")
    sim.add_argument("--kp", type=_gains, default=100.0, help="K_p, one value or five comma-separated")
    sim.add_argument("--kd", type=_gains, default=100.0, help="K_d, one value or five comma-separated")
    sim.add_argument("--method", choices=("cvodes", "rk4"), default="cvodes")
    sim.add_argument("--dt", type=float, default=1e-3, help="sample time and RK4 step [s]")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument("--no-preflight", action="store_true",
                     help="skip the pre-flight of the task and of the closed-form transient")
    sim.set_defaults(run=_simulate)
    gen = sub.add_parser("codegen", help="write the C code of the paper's controller")
    gen.add_argument("--out", required=True, help="output directory (codegen/ in the repository)")
    gen.add_argument("--parametric", action="store_true",
                     help="payload and link masses as runtime parameters too (slower law)")
    gen.set_defaults(run=_codegen)
    swp = sub.add_parser("sweep", help="regularity margins over the workspace: sweep.npz and heat maps")
    swp.add_argument("--out", required=True, help="output directory")
    swp.add_argument("--resolution", type=int, default=181, help="grid points per axis (default 181)")
    swp.add_argument("--platform-threshold", type=float, default=None,
                     help="threshold of the platform margin [m from the wheel axle] (default 0.02)")
    swp.add_argument("--arm-threshold", type=float, default=None,
                     help="threshold of the arm margin [m of lever arm] (default 0.01)")
    swp.add_argument("--progress", action="store_true", help="progress bar on stderr")
    swp.set_defaults(run=_sweep)
    gal = sub.add_parser("gallery", help="run the gallery robots (other platforms and arms): figures, gallery.json")
    gal.add_argument("--out", required=True, help="output directory")
    gal.set_defaults(run=_gallery)
    pln = sub.add_parser("plan", help="plan the free outputs and start of the demonstration tasks (IPOPT)")
    pln.add_argument("--out", required=True, help="output directory")
    pln.add_argument("--task", choices=("all", "backward", "u_turn", "paper_a_minus"), default="all")
    pln.set_defaults(run=_plan)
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
