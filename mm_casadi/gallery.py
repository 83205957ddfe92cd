"""Presets beyond the paper: one robot per platform class and arm route, each with a task of its own.

Every robot here is a description only (platform, arm, outputs, task), written once as a
packaged scenario file (``mm_casadi/data/<name>.toml``, linked from ``examples/``) that these
functions load: nothing outside it was edited to make it work. ``notebooks/robot_gallery.ipynb``
runs them all.
"""
from __future__ import annotations

from importlib import resources

import numpy as np

from .scenario import Scenario
from .scenario_file.files import load_scenario

__all__ = ["rrr_dh_rows", "rrr_unicycle_scenario", "urdf_offset_scenario", "omni_scenario",
           "gallery_scenarios", "preset_file", "RTR_URDF"]

#: The paper's RTR arm as a URDF file shipped with the package (``paper.rtr_urdf()`` writes it).
RTR_URDF = resources.files("mm_casadi") / "data" / "rtr_arm.urdf"


def rrr_dh_rows() -> list:
    """A 3-DOF anthropomorphic (elbow) arm as standard DH rows: a 0.25 m column (base yaw q1),
    a 0.30 m upper arm (shoulder q2) and a 0.25 m forearm (elbow q3), uniform links."""
    rod = lambda m, L: (0.0, m * L**2 / 12, m * L**2 / 12)  # noqa: E731 (about x, the rod's axis)
    return [
        dict(name="q1", type="revolute", d=0.25, alpha=np.pi / 2, mass=1.5, com=(0, -0.125, 0),
             inertia=(1.5 * 0.25**2 / 12, 0.002, 1.5 * 0.25**2 / 12)),
        dict(name="q2", type="revolute", a=0.30, mass=1.0, com=(-0.15, 0, 0), inertia=rod(1.0, 0.30)),
        dict(name="q3", type="revolute", a=0.25, mass=0.6, com=(-0.125, 0, 0), inertia=rod(0.6, 0.25)),
    ]


def preset_file(name: str):
    """The packaged scenario file of the preset ``name`` (``mm_casadi/data/<name>.toml``; the
    ``examples/`` files link to them): the one description of each gallery robot and task."""
    return resources.files("mm_casadi") / "data" / f"{name}.toml"


def _preset(name: str, **overrides) -> Scenario:
    """The scenario of a packaged preset file, with ``overrides`` by key path (None: the file's)."""
    given = {k: (list(v) if isinstance(v, (tuple, list, np.ndarray)) else v) for k, v in overrides.items()
             if v is not None}
    return load_scenario(preset_file(name), given).scenario


def rrr_unicycle_scenario(Kp=None, Kd=None, t_final=None) -> Scenario:
    """An elbow arm from DH rows (:func:`rrr_dh_rows`) on the paper's unicycle, mounted at
    (0.15, 0, 0.1) m (``mm_casadi/data/rrr_unicycle.toml``).

    The platform drives forward along a gentle S while the tool, ahead of the wheel axle, waves
    sideways and up and down in the platform frame. Critically damped gains by default
    (``Kp = 25``, ``Kd = 10``, 8 s); arguments replace the file's values.
    """
    return _preset("rrr_unicycle", **{"controller.Kp": Kp, "controller.Kd": Kd, "run.t_final": t_final})


def urdf_offset_scenario(Kp=None, Kd=None, d=None, t_final=None) -> Scenario:
    """The paper's RTR arm read from its URDF (:data:`RTR_URDF`), on a differential drive whose
    mass centre is ``d`` (0.1 m) ahead of the wheel axle: the singular line is the axle,
    ``x_p + d = 0`` (``mm_casadi/data/urdf_offset.toml``).

    The end-effector follows a curved floor path while the arm sweeps it sideways; gains
    ``Kp = (100, 100, 64, 64, 64)``, ``Kd = (20, 20, 16, 16, 16)``, 8 s unless given.
    """
    return _preset("urdf_offset", **{"controller.Kp": Kp, "controller.Kd": Kd, "platform.d": d,
                                     "run.t_final": t_final})


def omni_scenario(Kp=None, Kd=None, t_final=None) -> Scenario:
    """The paper's RTR arm on a three-wheel omnidirectional platform (class (3, 0))
    (``mm_casadi/data/omni.toml``).

    Three platform inputs, so ``y1 = (X, Y, θ)``: the tool's world position and the heading.
    ``det Φ_m ≡ 1`` and no zero dynamics remain: the platform circles while turning on itself
    (``Kp = 36``, ``Kd = 12``, 8 s unless given).
    """
    return _preset("omni", **{"controller.Kp": Kp, "controller.Kd": Kd, "run.t_final": t_final})


def gallery_scenarios() -> dict:
    """The gallery's scenarios by name (the paper's first)."""
    from .paper import paper_scenario

    return {"paper": paper_scenario(), "rrr_unicycle": rrr_unicycle_scenario(),
            "urdf_offset": urdf_offset_scenario(), "omni": omni_scenario()}
