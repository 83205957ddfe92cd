"""Wheeled mobile platforms, one class per file, each a subclass of :class:`Platform`."""
from .base import Platform
from .car_like import CarLikePlatform
from .omni import OmniPlatform
from .unicycle import UnicyclePlatform

__all__ = ["Platform", "UnicyclePlatform", "OmniPlatform", "CarLikePlatform"]
