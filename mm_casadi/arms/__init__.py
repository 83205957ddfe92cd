"""Onboard arms, each a subclass of :class:`Arm`: the paper's RTR, and any serial chain (DH, URDF with locked joints)."""
from .base import Arm
from .rtr import RTRArm
from .inertial import Inertial
from .serial import Joint, SerialArm, rpy_matrix
from .urdf import UrdfTree

__all__ = ["Arm", "RTRArm", "SerialArm", "Joint", "Inertial", "rpy_matrix", "UrdfTree"]
