"""Wheeled mobile platforms, one class per file, each a subclass of :class:`Platform`."""
from ..registry import PLATFORMS
from .base import Platform
from .car_like import CarLikePlatform
from .omni import OmniPlatform
from .unicycle import UnicyclePlatform

for _name, _cls in (("unicycle", UnicyclePlatform), ("omni", OmniPlatform), ("car_like", CarLikePlatform)):
    PLATFORMS.register(_name, _cls)

__all__ = ["Platform", "UnicyclePlatform", "OmniPlatform", "CarLikePlatform"]
