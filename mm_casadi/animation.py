"""Animation of a run: top and side views (as Figs. 7–8) of the platform and arm from forward kinematics, as GIF or MP4."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["animate", "frame_indices"]


def frame_indices(t, fps: float) -> np.ndarray:
    """Sample indices of the frames at ``k / fps`` for ``k = 0 … ⌊t_end · fps⌋`` (nearest sample)."""
    t = np.asarray(t, dtype=float)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a finite frame rate > 0, got {fps!r}")
    times = np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps + t[0]
    return np.clip(np.searchsorted(t, times - 1e-12), 0, t.size - 1)


def _desired_tool(result, labels) -> np.ndarray | None:
    """The desired tool point in the world (N, 3) where the outputs give it: X and Y from world
    outputs, the height from ``Z`` or ``z_p`` (the platform frame is level); else None."""
    columns = [next((labels.index(n) for n in names if n in labels), None)
               for names in (("X",), ("Y",), ("Z", "z_p"))]
    if None in columns[:2]:
        return None
    return np.column_stack([result.yd[:, c] if c is not None else np.full(result.t.size, np.nan) for c in columns])


def animate(result, robot, path, fps: float = 20.0, labels=None, dpi: int = 80) -> int:
    """Write an animation of ``result`` to ``path`` (``.gif`` through Pillow, ``.mp4`` through ffmpeg).

    Two views follow the platform: the top view (X, Y) with the platform outline and wheel
    axle, the arm's frames and the end-effector's actual and desired traces, and the side view
    (X, Z) of the arm. Postures come from the robot's forward kinematics, so any robot of the
    package can be animated.

    Parameters
    ----------
    result : SimulationResult
    robot : MobileManipulator
        The simulated robot (the plant).
    path : path
        Output file; the suffix picks the format.
    fps : float
        Frames per second of simulated time: ``⌊t_end · fps⌋ + 1`` frames, played in real time.
    labels : sequence of str, optional
        Output labels (``controller.outputs.labels``), to draw the desired tool trace.
    dpi : int
        Resolution of the frames.

    Returns
    -------
    int
        Number of frames written.

    Raises
    ------
    ValueError
        An unknown suffix, ``.mp4`` without ffmpeg, or a bad frame rate.
    """
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from PIL import Image

    from .plots import _kinematics

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation file must end in .gif or .mp4, got {path.name!r}")
    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ValueError("an .mp4 animation needs ffmpeg on PATH (write a .gif instead)")
    frames = frame_indices(result.t, fps)
    posture = _kinematics(robot)
    poses = [[np.asarray(v) for v in posture(q)] for q in result.q[frames]]
    origins = np.array([p[0].ravel() for p in poses])
    footprints, arms = np.stack([p[1] for p in poses]), np.stack([p[2] for p in poses])
    tool = np.asarray(ca.Function("tool", [robot.q], [robot.end_effector_world()]).map(result.t.size)(result.q.T)).T
    desired = _desired_tool(result, list(labels)) if labels is not None else None

    reach = max(np.abs(footprints[:, :, :2] - origins[:, None, :2]).max(), np.abs(arms[:, :, :2] - origins[:, None, :2]).max())
    half = 1.3 * reach + 0.1
    z_all = np.r_[arms[:, :, 2].ravel(), tool[:, 2]]
    z_low, z_high = z_all.min() - 0.1 * half, z_all.max() + 0.1 * half

    fig, (top, side) = plt.subplots(1, 2, figsize=(9, 4.4), dpi=dpi, constrained_layout=True)
    for ax, ylabel in ((top, "Y [m]"), (side, "Z [m]")):
        ax.set(xlabel="X [m]", ylabel=ylabel, aspect="equal")
        ax.grid(alpha=0.3)
    top.set_title("top view")
    side.set_title("side view (heights from the arm's zero)")
    if desired is not None:
        top.plot(desired[:, 0], desired[:, 1], "k--", lw=1, label="desired end-effector")
        side.plot(desired[:, 0], desired[:, 2], "k--", lw=1)
    top.plot(result.q[:, 0], result.q[:, 1], color="0.7", lw=1, label="platform")
    ee_top, = top.plot([], [], color="C0", lw=2, label="end-effector")
    ee_side, = side.plot([], [], color="C0", lw=2)
    body, = top.plot([], [], color="0.3", lw=1.2)
    arm_top, = top.plot([], [], "o-", color="C3", lw=1.5, ms=3)
    arm_side, = side.plot([], [], "o-", color="C3", lw=1.5, ms=3)
    clock = top.text(0.02, 0.95, "", transform=top.transAxes, va="top")
    top.legend(fontsize=7, loc="lower right")

    def draw(k):
        i, (x, y, _) = frames[k], origins[k]
        ee_top.set_data(tool[:i + 1, 0], tool[:i + 1, 1])
        ee_side.set_data(tool[:i + 1, 0], tool[:i + 1, 2])
        body.set_data(footprints[k][:, 0], footprints[k][:, 1])
        arm_top.set_data(arms[k][:, 0], arms[k][:, 1])
        arm_side.set_data(arms[k][:, 0], arms[k][:, 2])
        top.set(xlim=(x - half, x + half), ylim=(y - half, y + half))
        side.set(xlim=(x - half, x + half), ylim=(z_low, z_high))
        clock.set_text(f"t = {result.t[i]:.2f} s")
        return ee_top, ee_side, body, arm_top, arm_side, clock

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")  # laid out once: every frame has the same axes
    if suffix == ".gif":  # one draw per frame, straight to Pillow
        images = []
        for k in range(frames.size):
            draw(k)
            fig.canvas.draw()
            images.append(Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[:, :, :3]).quantize(colors=64))
        images[0].save(path, save_all=True, append_images=images[1:], duration=1000.0 / fps, loop=0)
    else:
        writer = animation.FFMpegWriter(fps=fps)
        with writer.saving(fig, str(path), dpi):
            for k in range(frames.size):
                draw(k)
                writer.grab_frame()
    plt.close(fig)
    return int(frames.size)
