"""Onboard arms, each a subclass of :class:`Arm`."""
from .base import Arm
from .rtr import RTRArm

__all__ = ["Arm", "RTRArm"]
