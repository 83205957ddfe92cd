"""Onboard arms, each a subclass of :class:`Arm`: the paper's RTR, and any serial chain (DH, URDF)."""
from .base import Arm
from .rtr import RTRArm
from .serial import Inertial, Joint, SerialArm, rpy_matrix

__all__ = ["Arm", "RTRArm", "SerialArm", "Joint", "Inertial", "rpy_matrix"]
