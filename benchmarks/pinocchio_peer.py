"""Pinocchio (pip ``pin``, the ``bench`` extra) as a peer: the paper's robot as an 8-DoF tree, ``rnea``/``crba`` from Python.

The tree: prismatic x, prismatic y, revolute z (the platform's pose; platform body), the two
wheels (revolute about the axle), then the RTR arm as in ``mm_casadi/data/rtr_arm.urdf`` at the
arm's mount. Unconstrained: Pinocchio's rigid-body algorithms on the same coordinates, masses
and inertias, not the nonholonomic reduced model of the law. Checked against the package's own
model: the CRBA mass matrix equals the unconstrained M(q) of ``build_model`` (``mass_matrix_check``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["load", "paper_tree"]


def load():
    """``(pinocchio, None)``, or ``(None, reason)`` when ``pin`` is not installed."""
    try:
        import pinocchio
    except ImportError as exc:
        return None, f"Pinocchio not installed (`pip install pin`, in the `bench` extra): {exc}"
    return pinocchio, None


def _body(pin, mass, com, diagonal):
    return pin.Inertia(mass, np.asarray(com, float), np.diag(np.asarray(diagonal, float)))


def paper_tree(pin, params):
    """The paper's robot as a Pinocchio model (8 joints in the package's order of q)."""
    p = params
    model = pin.Model()
    eye = pin.SE3.Identity()
    massless = pin.Inertia.Zero()
    j = model.addJoint(0, pin.JointModelPX(), eye, "x")
    model.appendBodyToJoint(j, massless, eye)
    j = model.addJoint(j, pin.JointModelPY(), eye, "y")
    model.appendBodyToJoint(j, massless, eye)
    base = model.addJoint(j, pin.JointModelRZ(), eye, "theta")
    model.appendBodyToJoint(base, _body(pin, p.m_p, [0, 0, 0], [p.I_p, p.I_p, p.I_p]), eye)
    for name, side in (("phi_R", -1.0), ("phi_L", 1.0)):  # wheels on the axle, y = ∓b
        w = model.addJoint(base, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, side * p.b, 0.0])), name)
        model.appendBodyToJoint(w, _body(pin, p.m_w, [0, 0, 0], [p.I_wd, p.I_w, p.I_wd]), eye)
    j1 = model.addJoint(base, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([p.a, 0.0, 0.0])), "theta1")
    model.appendBodyToJoint(j1, _body(pin, p.m1, [0, 0, 0], [p.I1, p.I1, p.I1]), eye)
    j2 = model.addJoint(j1, pin.JointModelPZ(), eye, "theta2")
    model.appendBodyToJoint(j2, _body(pin, p.m2, [p.l2 / 2, 0, 0], [0.0, p.I2, p.I2]), eye)
    j3 = model.addJoint(j2, pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])),
                        pin.SE3(np.eye(3), np.array([p.l2, 0.0, 0.0])), "theta3")
    model.appendBodyToJoint(j3, _body(pin, p.m3, [p.l3 / 2, 0, 0], [0.0, p.I3, p.I3]), eye)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -p.g, 0.0, 0.0, 0.0]))
    return model
