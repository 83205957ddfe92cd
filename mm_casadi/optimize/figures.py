"""Figures of the optimisers: naive vs planned reference, chosen vs paper gains, the design measure."""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plan_figure", "gains_figure", "design_figure", "readme_figures"]


def plan_figure(task, outputs, naive, planned, epsilon):
    """World paths, margins and heading of the naive (``naive``) and planned (``planned``) runs.

    Both are :class:`~mm_casadi.SimulationResult` (the naive one may have stopped early); the
    margins are the policy's (``outputs.margins``), in their units, with the bounds ``epsilon``.
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    runs = (("naive", naive, "C3"), ("planned", planned, "C0"))
    ax = axes[0]
    ax.plot(*task.world(planned.t)[0].T, color="0.6", lw=5, alpha=0.4, label="world task $y_{1d}$")
    for label, r, c in runs:
        ax.plot(r.y[:, 0], r.y[:, 1], color=c, lw=1.5, label=f"end-effector, {label}")
        ax.plot(r.q[:, 0], r.q[:, 1], "--", color=c, lw=1, label=f"axle midpoint, {label}")
        if not r.completed:
            ax.plot(r.q[-1, 0], r.q[-1, 1], "x", color=c, ms=9, mew=2)
    ax.set(xlabel="X [m]", ylabel="Y [m]", title=f"{task.name}: paths")
    span = np.ptp(np.r_[planned.q[:, :2], planned.y[:, :2]], axis=0)
    if span.max() < 4 * max(span.min(), 0.25):  # equal axes unless the path is long and flat
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=6, loc="best")
    ax = axes[1]
    names = outputs.condition_names
    for label, r, c in runs:
        margins = outputs.margins(r.q)
        for name, ls in zip(names, ("-", ":")):
            ax.semilogy(r.t, np.abs(margins[name]), ls, color=c, lw=1.5, label=f"{name} {label}")
    for e, ls in zip(epsilon, ("-", ":")):
        ax.axhline(e, color="k", ls=ls, lw=0.8)
    stop = "" if naive.completed else f"; naive stops at {naive.event.time:.2f} s ({naive.event.condition})"
    unit = outputs.conditions[0].unit
    ax.set(xlabel="t [s]", ylabel=f"margin [{unit}]" if unit else "margin",
           title="margins (black: ε)" + stop, xlim=(0, planned.t[-1]))
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7)
    ax = axes[2]
    for label, r, c in runs:
        ax.plot(r.t, r.q[:, 2], color=c, label=label)
    ax.set(xlabel="t [s]", ylabel=r"$\theta$ [rad]", title="heading (zero dynamics)", xlim=(0, planned.t[-1]))
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    return fig


def gains_figure(paper, chosen, u_max, labels):
    """Errors and scaled inputs ``|u|/u_max`` of the paper's gains vs the chosen ones."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), constrained_layout=True)
    for i, label in enumerate(labels):
        axes[0].plot(chosen.t, chosen.e[:, i], color=f"C{i}", label=f"$e_{{{label}}}$ chosen")
        axes[0].plot(paper.t, paper.e[:, i], ":", color=f"C{i}", lw=1)
    axes[0].set(xlabel="t [s]", ylabel="error [m]", title="errors: chosen gains (solid), "
                "$K_p = K_d = 100$ (dotted)", xlim=(0, 2))
    axes[0].legend(fontsize=7)
    for name, r, ls in (("chosen", chosen, "-"), ("$K_p = K_d = 100$", paper, ":")):
        axes[1].semilogy(r.t, (np.abs(r.u) / u_max).max(axis=1), ls, label=name)
    axes[1].axhline(1.0, color="k", lw=0.8)
    axes[1].set(xlabel="t [s]", ylabel=r"$\max_j |u_j| / u_{\max,j}$", title="inputs against the limits",
                xlim=(0, 2))
    axes[1].legend(fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    return fig


def design_figure(design, grid, name: str = "a [m]"):
    """The soft-min regularity measure over the design range, the optimum and its 10 % band."""
    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    ax.plot(grid, [design.measure(v) for v in grid], label="soft-min of margins / ε")
    ax.axvline(design.value, color="C3", label=f"optimum {design.value:.3f}")
    ax.axvspan(design.value - design.tolerance, design.value + design.tolerance, color="C3", alpha=0.15,
               label=f"10 % band by the curvature: ±{design.tolerance:.3f}")
    ax.set(xlabel=name, ylabel="J", title="design: mount offset over the paper's platform-frame task")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def readme_figures(out_dir) -> list:
    """Write ``opt_gains.png`` and ``opt_design.png`` (the plan figures come from ``mm-casadi plan``)."""
    import mm_casadi as mm  # noqa: PLC0415 (figures sit downstream of everything)

    from .design import choose_design  # noqa: PLC0415
    from .gains import choose_gains  # noqa: PLC0415
    from .tasks import EPSILON, TORQUE_LIMITS  # noqa: PLC0415

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = mm.paper_scenario()
    outputs = sc.controller.outputs
    gains = choose_gains(outputs, sc.trajectory, sc.q0, sc.z0, TORQUE_LIMITS)
    chosen = mm.simulate(sc.robot, mm.DecouplingController(sc.robot, outputs, gains.Kp, gains.Kd),
                         sc.trajectory, 3.0, sc.q0, sc.z0)
    paper = mm.simulate(sc.robot, sc.controller, sc.trajectory, 3.0, sc.q0, sc.z0)
    t = np.linspace(0, np.pi, 41)
    targets = np.c_[np.full_like(t, 0.5), -0.3 * np.cos(2 * t), np.zeros_like(t)]
    design = choose_design(lambda a: mm.paper_robot(a=a), outputs, (0.0, 0.45), targets, scale=EPSILON)
    figures = {"opt_gains": gains_figure(paper, chosen, TORQUE_LIMITS, outputs.labels),
               "opt_design": design_figure(design, np.linspace(0.02, 0.4, 120))}
    written = []
    for name, fig in figures.items():
        fig.savefig(out / f"{name}.png", dpi=110)
        plt.close(fig)
        written.append(out / f"{name}.png")
    return written


if __name__ == "__main__":  # python -m mm_casadi.optimize.figures DIR
    print("wrote " + ", ".join(str(p) for p in readme_figures(sys.argv[1] if len(sys.argv) > 1 else ".")))
