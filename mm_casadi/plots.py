"""Figures of a closed-loop run in the paper's numbering: errors (Figs. 2–6), XY (Fig. 7), XZ (Fig. 8)."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

from .bodies import rotation_matrix

__all__ = ["plain_text", "error_figure", "posture_xy_figure", "posture_xz_figure", "paper_figures", "gallery_figures",
           "heatmap", "sweep_figures", "save_figures", "FORMATS", "MARGIN_LABELS"]


#: Formats :func:`save_figures` writes.
FORMATS = ("png", "svg", "pdf")


def _decade(values) -> int:
    """Power of ten to divide tiny ``values`` by so that the axis needs no offset text (which
    would collide with the title); 0 for values of ordinary size."""
    peak = float(np.nanmax(np.abs(values))) if np.size(values) else 0.0
    return int(np.floor(np.log10(peak))) if 0.0 < peak < 1e-2 else 0


def plain_text(name: str) -> str:
    """``name`` (any joint, link or output label: ``wrist_1_joint``, ``e_x[tool]``, ``$x``) as
    Matplotlib text that renders verbatim: outside ``$…$`` only ``$`` starts mathtext."""
    return str(name).replace("$", r"\$")


def error_figure(result, index: int, Kp=None, Kd=None, label: str | None = None, closed_form=None):
    """Tracking error of output ``index`` in its unit with the closed-form curve overlaid.

    The output is named by ``result.output_labels`` (``X``, ``Y``, ``x_p``, any URDF joint
    name, rendered verbatim) with the unit of ``result.output_units`` (``m``, ``rad``); the
    closed form is ``ë + K_d ė + K_p e = 0``'s with the gains (the result's own by default), or
    the ``closed_form`` errors ``(N, ny)`` given (another law's error dynamics, e.g. third order).
    """
    fig, ax = plt.subplots(figsize=(6, 3.4), constrained_layout=True)
    name = plain_text(result.output_labels[index])
    base_unit = plain_text(result.output_units[index] or "-")
    ref = (result.closed_form(Kp, Kd) if closed_form is None else np.asarray(closed_form))[:, index]
    defined = np.isfinite(ref)  # a hybrid law's closed form starts at its switch (start from rest)
    decade = _decade(np.r_[result.e[:, index], ref[defined]])
    scale = 10.0 ** decade
    ax.plot(result.t, result.e[:, index] / scale, lw=2.2, label="simulated")
    ax.plot(result.t, ref / scale, "--", color="k", lw=1.0,
            label=r"closed form of $\ddot e + K_d \dot e + K_p e = 0$" if closed_form is None
            else "closed form of the law's error dynamics")
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    deviation = np.abs(result.e[defined, index] - ref[defined]).max() if defined.any() else np.nan
    since = f" from t = {result.t[defined][0]:.3g} s" if defined.any() and not defined.all() else ""
    unit = f"$10^{{{decade}}}$ {base_unit}" if decade else base_unit
    ax.set(xlabel="t [s]", ylabel=f"$e$ of {name} [{unit}]",
           title=f"Tracking error of {name}" + (f" ({plain_text(label)})" if label else "")
           + f"\nmax |sim − closed form|{since} = {deviation:.1e} {base_unit}")
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _kinematics(robot):
    """``q -> (platform origin (3), footprint (F, 3), arm chain (K, 3))`` in the world, from
    forward kinematics: the platform's outline and wheel axle, then every arm frame and the tool."""
    origin, chain = robot.platform.frame(robot.q_m)
    R = rotation_matrix(chain)
    outline = ca.DM(np.c_[robot.platform.footprint(), np.zeros(len(robot.platform.footprint()))].T)
    footprint = ca.repmat(origin, 1, outline.shape[1]) + ca.mtimes(R, outline)
    frames = robot.arm.frames(robot.q_r)
    joints = [origin + ca.mtimes(R, p) for p, _ in frames.values()]
    return ca.Function("posture", [robot.q], [origin, footprint.T, ca.horzcat(*joints).T])


def _snapshot_indices(result, n):
    return np.unique(np.linspace(0, result.t.size - 1, n).round().astype(int))


def _draw_postures(ax, result, robot, indices):
    posture = _kinematics(robot)
    for k in indices:
        _, footprint, arm = (np.asarray(v) for v in posture(result.q[k]))
        first = k == indices[0]  # one legend entry per drawn part
        ax.plot(footprint[:, 0], footprint[:, 1], color="0.4", lw=0.8,
                label="platform outline, wheel axle" if first else None)
        ax.plot(arm[:, 0], arm[:, 1], "o-", color="C3", lw=1.2, ms=3, label="arm's frames" if first else None)


def _stretched(ax) -> str:
    """Which axis the panel's (autoscaled) limits draw at the larger scale: ``"Y stretched"``,
    ``"X stretched"`` or ``"to scale"`` (within 5 %), from the panel's size in the figure."""
    box, (width, height) = ax.get_position(), ax.figure.get_size_inches()
    x_scale = box.width * width / np.ptp(ax.get_xlim())  # inches per metre
    y_scale = box.height * height / np.ptp(ax.get_ylim())
    return "Y stretched" if y_scale > 1.05 * x_scale else "X stretched" if x_scale > 1.05 * y_scale else "to scale"


def posture_xy_figure(result, robot, snapshots: int = 6, zoom_time: float = 1.0):
    """Fig. 7: desired line, end-effector and platform paths, platform and arm snapshots (XY).

    Top: the whole run (its title says which axis is stretched); bottom: the first
    ``zoom_time`` seconds to scale.
    """
    fig, (whole, zoom) = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True,
                                      gridspec_kw={"height_ratios": [1, 1.6]})
    early = result.t <= zoom_time
    for ax, mask in ((whole, slice(None)), (zoom, early)):
        ax.plot(result.yd[mask, 0], result.yd[mask, 1], "k--", lw=1, label="desired end-effector path")
        ax.plot(result.y[mask, 0], result.y[mask, 1], lw=2, label="end-effector")
        ax.plot(result.q[mask, 0], result.q[mask, 1], lw=1.5, label="platform mass centre")
        ax.grid(alpha=0.3)
    _draw_postures(whole, result, robot, _snapshot_indices(result, snapshots))
    _draw_postures(zoom, result, robot, np.flatnonzero(early)[:: max(1, early.sum() // 5)])
    whole.set(xlabel="X [m]", ylabel="Y [m]")
    whole.set_title(f"Fig. 7 — posture on the XY plane ({_stretched(whole)})")
    zoom.set(xlabel="X [m]", ylabel="Y [m]", aspect="equal", title=f"first {zoom_time:g} s to scale")
    fig.legend(*whole.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    return fig


def posture_xz_figure(result, robot, snapshots: int = 6, zoom_time: float = 1.0):
    """Fig. 8: vertical projection on the XZ plane: end-effector path and arm snapshots.

    Top: the whole run; bottom: the first ``zoom_time`` seconds to scale.
    """
    fig, (whole, zoom) = plt.subplots(2, 1, figsize=(8, 5.2), constrained_layout=True,
                                      gridspec_kw={"height_ratios": [1.5, 1]})
    posture = _kinematics(robot)
    world = robot.end_effector_world()
    ee_path = np.asarray(ca.Function("tool", [robot.q], [world]).map(result.t.size)(result.q.T)).T
    early = result.t <= zoom_time
    for ax, mask, indices in ((whole, slice(None), _snapshot_indices(result, snapshots)),
                              (zoom, early, np.flatnonzero(early)[:: max(1, early.sum() // 4)])):
        ax.plot(result.yd[mask, 0], result.yd[mask, 4], "k--", lw=1, label="desired end-effector height")
        ax.plot(ee_path[mask, 0], ee_path[mask, 2], lw=2, label="end-effector")
        for k in indices:
            arm = np.asarray(posture(result.q[k])[2])
            ax.plot(arm[:, 0], arm[:, 2], "o-", color="C3", lw=1.2, ms=3,
                    label="arm's frames" if k == indices[0] else None)
        ax.set(xlabel="X [m]", ylabel="Z [m]")
        ax.grid(alpha=0.3)
    whole.set_title("Fig. 8 — vertical projection on the XZ plane (heights from the arm's zero)")
    zoom.set(aspect="equal", title=f"first {zoom_time:g} s to scale")
    fig.legend(*whole.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    return fig


def paper_figures(result, robot, Kp=None, Kd=None, closed_form=None) -> dict:
    """Figures of a run keyed by the paper's numbering: the errors ``fig2`` … ``fig6`` (for the
    paper's five outputs; ``error_y1`` … for any other count) and the postures ``fig7``,
    ``fig8`` (the closed form as in :func:`error_figure`)."""
    ny = result.e.shape[1]
    key = (lambda i: f"fig{i + 2}") if ny == 5 else (lambda i: f"error_y{i + 1}")  # noqa: E731
    figures = {key(i): error_figure(result, i, Kp, Kd, closed_form=closed_form) for i in range(ny)}
    figures["fig7"] = posture_xy_figure(result, robot)
    figures["fig8"] = posture_xz_figure(result, robot)
    return figures


def gallery_figures(runs: dict) -> dict:
    """For ``{name: (scenario, result)}``: the deviation of every output error from its closed
    form over time (``gallery_errors``), and each robot's top view (``gallery_postures``)."""
    errors, ax = plt.subplots(figsize=(8, 3.6), constrained_layout=True)
    for k, (name, (scenario, result)) in enumerate(runs.items()):
        closed = scenario.closed_form(result)  # the law's own error dynamics
        ax.semilogy(result.t, np.abs(result.e - closed).max(axis=1) + 1e-17, color=f"C{k}", lw=1.2,
                    label=f"{name} ({type(scenario.robot.platform).__name__}, {type(scenario.robot.arm).__name__})")
    ax.set(xlabel="t [s]", ylabel="max_i |e_i − closed form| [m]",
           title="Every gallery robot obeys ë + K_d ė + K_p e = 0 (CVODES, rtol 1e-12)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    rows = (len(runs) + 1) // 2
    postures, axes = plt.subplots(rows, 2, figsize=(11, 3.6 * rows), constrained_layout=True)
    for ax, (name, (scenario, result)) in zip(np.ravel(axes), runs.items()):
        robot = scenario.robot
        ax.plot(result.yd[:, 0], result.yd[:, 1], "k--", lw=1, label="desired")
        ax.plot(result.y[:, 0], result.y[:, 1], lw=2, label="end-effector")
        ax.plot(result.q[:, 0], result.q[:, 1], lw=1.2, label="platform")
        _draw_postures(ax, result, robot, _snapshot_indices(result, 5))
        ax.set(title=f"{name}: {type(robot.platform).__name__} + {type(robot.arm).__name__}",
               xlabel="X [m]", ylabel="Y [m]")
        ax.set_aspect("equal", adjustable="datalim")  # platforms drawn as they are, not sheared
        ax.grid(alpha=0.3)
    np.ravel(axes)[0].legend(fontsize=7, loc="lower right")
    return {"gallery_errors": errors, "gallery_postures": postures}


def heatmap(ax, x, y, values, title: str, xlabel: str, ylabel: str, clabel: str | None = None):
    """Signed heat map of ``values[i, j]`` on ``x[i] × y[j]`` with its zero level drawn and
    its colour bar labelled ``clabel``."""
    lim = np.nanmax(np.abs(values)) if np.any(np.isfinite(values)) else 1.0
    mesh = ax.pcolormesh(x, y, values.T, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
    if np.nanmin(values) < 0 < np.nanmax(values):
        ax.contour(x, y, values.T, levels=[0.0], colors="k", linewidths=1)
    ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
    ax.figure.colorbar(mesh, ax=ax, label=clabel)
    return mesh


#: Colour bar labels of the margins; the units are those of the paper's outputs (Φ_m maps
#: half rim speeds [m/s] to (Ẋ, Ẏ) [m/s]; Φ_r maps (θ̇1, θ̇2, θ̇3) to platform-frame rates).
MARGIN_LABELS = {"det_Phi_m": "det Φ_m [1] (dimensionless)", "det_Phi_r": "det Φ_r [m²]"}


def sweep_figures(joint, plane=None) -> dict:
    """Heat maps of a joint-space sweep (``sweep_joint``) and of a platform-frame sweep at its
    first z_p (``sweep_platform``), as made by :mod:`mm_casadi.regularity`."""
    figures = {}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    (n1, a1), (n2, a2) = list(joint.axes.items())[:2]  # the sweep's first two joints
    for ax, name in zip(axes, ("det_Phi_m", "det_Phi_r")):
        values = getattr(joint, name).reshape(len(a1), len(a2), -1)[:, :, 0]
        heatmap(ax, a1, a2, values, f"{name} ({joint.outputs})", f"{n1}", f"{n2}", MARGIN_LABELS[name])
    figures["sweep_joint"] = fig
    if plane is not None:
        xs, ys = plane.axes["x_p"], plane.axes["y_p"]
        fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), constrained_layout=True)
        heatmap(axes[0], xs, ys, plane.det_Phi_m[0, :, :, 0], "det_Phi_m: x_p = 0 splits front/back",
                "x_p [m]", "y_p [m]", MARGIN_LABELS["det_Phi_m"])
        branches = list(plane.axes["branch"][:2])
        labels = ("θ3 ≤ 0", "θ3 ≥ 0") if branches == [-1, 1] else tuple(f"branch {b}" for b in branches)  # RTR closed form
        for ax, b, label in zip(axes[1:], range(min(2, len(plane.axes["branch"]))), labels):
            heatmap(ax, xs, ys, plane.det_Phi_r[b, :, :, 0], f"det_Phi_r, {label}", "x_p [m]", "y_p [m]",
                    MARGIN_LABELS["det_Phi_r"])
        for ax in axes:
            ax.set_aspect("equal")
        figures["sweep_platform"] = fig
    return figures


def save_figures(figures: dict, out_dir, dpi: float = 110, format: str = "png") -> list:
    """Save ``{name: Figure}`` as ``out_dir/<name>.<format>``, close them, return the paths.

    Parameters
    ----------
    dpi : float
        Resolution of raster output [dots per inch], > 0 (SVG and PDF are vector graphics).
    format : {"png", "svg", "pdf"}
    """
    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    if not (isinstance(dpi, (int, float)) and np.isfinite(dpi) and dpi > 0):
        raise ValueError(f"dpi must be a number > 0, got {dpi!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures.items():
        path = out / f"{name}.{format}"
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        paths.append(path)
    return paths
