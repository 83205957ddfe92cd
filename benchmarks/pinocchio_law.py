"""The complete law with Pinocchio's C++ API (``pinocchio_law.cpp``) beside the generated law (issue 20).

    from pinocchio_law import run_peer
    run_peer(controller, q, z, yd, yd_dot, yd_ddot, work_dir, n=..., rounds=..., callgrind_n=(n1, n2))

For a :class:`~mm_casadi.arms.SerialArm` on the unicycle with the scale table's outputs (tool (X, Y);
tool point in the platform frame, its yaw and pitch, joint coordinates). Headers: Pinocchio's and
Boost's from the ``pin`` wheel (``cmeel.prefix/include``), Eigen 3.4 from the ``casadi`` wheel; the
same optimisation flags as the generated law (``-O3 -fno-math-errno``), header-only (every template
instantiated and inlined in the one unit). Returns ``None`` and a reason where unavailable.
"""
from __future__ import annotations

import shutil
import subprocess
import sysconfig
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
           "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DNDEBUG"]


def include_dirs():
    """``(pinocchio/boost include, eigen include)`` inside the installed wheels, or ``None``."""
    site = Path(sysconfig.get_paths()["purelib"])
    pin, eigen = site / "cmeel.prefix" / "include", site / "casadi" / "include" / "eigen3"
    if not (pin / "pinocchio").is_dir() or not (eigen / "Eigen").is_dir():
        return None
    return pin, eigen


def describe(controller, gravity: float = 9.81) -> str:
    """The text description ``pinocchio_law.cpp`` reads; ``ValueError`` for robots it does not cover."""
    from mm_casadi.arms import SerialArm
    from mm_casadi.outputs import JointCoordinates, PlatformPoint, ToolAngle, WorldPoint
    from mm_casadi.platforms import UnicyclePlatform
    robot, spec = controller.robot, controller.outputs.spec
    P, arm = robot.platform, robot.arm
    if type(P) is not UnicyclePlatform or not isinstance(arm, SerialArm):
        raise ValueError("the C++ peer covers a SerialArm on the UnicyclePlatform")
    y2 = list(spec.y2)
    ok = (len(spec.y1) == 1 and isinstance(spec.y1[0], WorldPoint) and spec.y1[0].frame == "tool"
          and spec.y1[0].axes == "XY" and not any(spec.y1[0].offset)
          and isinstance(y2[0], PlatformPoint) and y2[0].frame == "tool" and y2[0].axes == "xyz")
    angles = [x for x in y2[1:] if isinstance(x, ToolAngle)]
    joints = [x for x in y2[1:] if isinstance(x, JointCoordinates)]
    ok = ok and [a.angle for a in angles] == ["yaw", "pitch"][:len(angles)] and \
        all(a.frame == "tool" and a.relative_to == "platform" for a in angles) and len(angles) + len(joints) == len(y2) - 1
    if not ok:
        raise ValueError(f"the C++ peer covers the scale table's outputs, not {spec}")
    names = [n for j in joints for n in (j.names or arm.joint_names)]
    g = float(gravity)
    f = lambda *vals: " ".join(repr(float(v)) for v in np.ravel(np.concatenate([np.ravel(v) for v in vals])))  # noqa: E731

    def inertial(m, com, I):
        I = np.asarray(I, float)
        return f(m, com, [I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])

    lines = [f(len(arm.joint_names), P.b, P.r, P.d, g),
             inertial(P.m_p, np.zeros(3), np.diag([P.I_p] * 3))]
    wheel = np.diag([P.I_wd, P.I_w, P.I_wd])
    lines += [inertial(P.m_w, np.zeros(3), wheel), inertial(P.m_w, np.zeros(3), wheel),
              f([-P.d, -P.b, 0.0]), f([-P.d, P.b, 0.0])]
    from mm_casadi.arms.serial import Inertial
    base = sum((i for _, i in arm.fixed), Inertial())
    lines += [inertial(base.mass, base.com, base.inertia), f(arm.mount_R, arm.mount_xyz)]
    for j in arm.joints:
        lines.append(f([0 if j.type == "revolute" else 1], j.axis, j.origin_R, j.origin_xyz))
        lines.append(inertial(j.inertial.mass, j.inertial.com, j.inertial.inertia))
    lines.append(f(arm.tool_R, arm.tool_xyz))
    lines.append(f([len(names)], [arm.joint_names.index(n) for n in names]))
    return "\n".join(lines) + "\n"


def build(work: Path) -> Path:
    dirs = include_dirs()
    if dirs is None:
        raise FileNotFoundError("Pinocchio's headers (pin wheel) or Eigen's (casadi wheel) not found")
    exe = work / "pinocchio_law"
    subprocess.run(["g++", "-std=c++17", "-O3", "-fno-math-errno", *DEFINES, f"-I{dirs[0]}", f"-I{dirs[1]}",
                    "-o", str(exe), str(HERE / "pinocchio_law.cpp")], check=True, capture_output=True, text=True)
    return exe


def run_peer(controller, values, work: Path, n: int, rounds: int, callgrind_n=None, exe=None) -> dict:
    """ns per law (best of ``rounds`` loops of ``n``), the torque it gives at ``values`` (q, z, yd,
    yd_dot, yd_ddot, Kp, Kd) beside the package's, and callgrind instructions per law (differenced).
    ``exe``: a program :func:`build` made before (it reads the robot at run time)."""
    work.mkdir(parents=True, exist_ok=True)
    try:
        (work / "robot.txt").write_text(describe(controller))
        exe = Path(exe) if exe else build(work)
    except (ValueError, FileNotFoundError, subprocess.CalledProcessError) as exc:
        reason = getattr(exc, "stderr", None) or str(exc)
        return {"skipped": str(reason).strip().splitlines()[-1][:300]}
    (work / "in.txt").write_text("\n".join(" ".join(repr(float(v)) for v in np.ravel(a)) for a in values) + "\n")
    out = subprocess.run([str(exe), str(work / "robot.txt"), str(work / "in.txt"), str(n), str(rounds)],
                         check=True, capture_output=True, text=True).stdout.split()
    nz = controller.robot.nz
    u = np.array([float(x) for x in out[1:1 + nz]])
    want = np.asarray(controller.law_with_gains(*values)[0]).ravel()
    res = {"ns_per_law": float(out[0]), "u_rel_error": float(np.abs(u - want).max() / np.abs(want).max())}
    if callgrind_n and shutil.which("valgrind"):
        counts = []
        for k in callgrind_n:
            f = work / f"cg.{k}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={f}", str(exe), str(work / "robot.txt"),
                            str(work / "in.txt"), str(k), "1"], check=True, capture_output=True)
            total = next(x for x in f.read_text().splitlines() if x.startswith(("summary:", "totals:")))
            counts.append(int(total.split()[1]))
        res["instructions_per_law"] = (counts[1] - counts[0]) / (callgrind_n[1] - callgrind_n[0])
    return res
