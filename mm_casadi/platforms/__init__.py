"""Wheeled mobile platforms, one class per file, each a subclass of :class:`Platform`."""
from ..registry import PLATFORMS
from .base import Platform
from .car_like import CarLikePlatform
from .dual_steer import DualSteerPlatform
from .omni import OmniPlatform
from .steered_wheel import SteeredWheelPlatform
from .unicycle import UnicyclePlatform

__all__ = ["Platform", "UnicyclePlatform", "OmniPlatform", "CarLikePlatform", "DualSteerPlatform",
           "SteeredWheelPlatform", "platform_of_class", "PLATFORM_CLASSES"]

#: The platform of each class ``(degree of mobility, degree of steerability)`` the package has.
PLATFORM_CLASSES = {cls.mobility_class: cls for cls in (OmniPlatform, UnicyclePlatform, SteeredWheelPlatform,
                                                        CarLikePlatform, DualSteerPlatform)}


def platform_of_class(mobility_class) -> type:
    """The platform class of Campion's class ``(m, s)`` (degree of mobility ``m``, degree of
    steerability ``s``): (3, 0) :class:`OmniPlatform`, (2, 0) :class:`UnicyclePlatform`,
    (2, 1) :class:`SteeredWheelPlatform`, (1, 1) :class:`CarLikePlatform`, (1, 2)
    :class:`DualSteerPlatform`. ``platform_of_class((1, 2))(**cls.default_parameters())`` builds one.

    Parameters
    ----------
    mobility_class : tuple of int
        ``(m, s)``.

    Raises
    ------
    ValueError
        A pair that is not one of those five classes (named, with the ones there are).
    """
    try:
        key = tuple(int(k) for k in mobility_class)
        if len(key) != 2 or key != tuple(mobility_class):
            raise ValueError
    except (TypeError, ValueError):
        raise ValueError(f"mobility_class must be a pair of integers (m, s), got {mobility_class!r}") from None
    if key not in PLATFORM_CLASSES:
        raise ValueError(f"no platform of class {key}: the package has {', '.join(map(str, PLATFORM_CLASSES))} "
                         "(m + s ≤ 3, m ≥ 1, s ≤ 2; classes (1, 2) and (2, 1) need three inputs)")
    return PLATFORM_CLASSES[key]


for _name, _cls in (("unicycle", UnicyclePlatform), ("omni", OmniPlatform), ("car_like", CarLikePlatform),
                    ("dual_steer", DualSteerPlatform), ("steered_wheel", SteeredWheelPlatform)):
    PLATFORMS.register(_name, _cls)  # the scenario files' platform.type
