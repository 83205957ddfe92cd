"""Registries: the types of each kind (platform, arm, output part, law) by the name a scenario file gives them.

Each type is registered once, where it is defined (platforms and laws) or where its scenario
table is described (arm routes and output parts, :mod:`mm_casadi.scenario_file.types`); the
scenario schema and builder iterate the registries instead of listing the types by hand.
"""
from __future__ import annotations

__all__ = ["Registry", "PLATFORMS", "ARMS", "OUTPUT_PARTS", "LAWS"]


class Registry:
    """Types of one ``kind`` by name, in registration order."""

    def __init__(self, kind: str):
        self.kind, self._types = kind, {}

    def register(self, name: str, entry=None):
        """Register ``entry`` as ``name`` (or, without ``entry``, decorate the class to register).

        Raises
        ------
        ValueError
            ``name`` already registered for another entry.
        """
        def add(value):
            if self._types.get(name, value) is not value:
                raise ValueError(f"{self.kind} type {name!r} is registered already ({self._types[name]!r})")
            self._types[name] = value
            return value

        return add if entry is None else add(entry)

    def names(self) -> tuple:
        """The registered names."""
        return tuple(self._types)

    def items(self):
        return self._types.items()

    def __contains__(self, name) -> bool:
        return name in self._types

    def __getitem__(self, name: str):
        if name not in self._types:
            raise ValueError(f"unknown {self.kind} type {name!r} (registered: {', '.join(self._types)})")
        return self._types[name]

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._types)})"


#: Platform classes (subclasses of :class:`~mm_casadi.platforms.Platform`, dataclasses whose
#: fields are the scenario table's keys).
PLATFORMS = Registry("platform")
#: Arm routes of a scenario file: :class:`~mm_casadi.scenario_file.types.TableType` entries.
ARMS = Registry("arm")
#: Output parts of ``outputs.y1`` / ``outputs.y2``: :class:`~mm_casadi.scenario_file.types.TableType` entries.
OUTPUT_PARTS = Registry("output part")
#: Control laws (:class:`~mm_casadi.laws.ControlLaw` subclasses): gains read by their
#: ``parameter_names``, extra options by their ``scenario_options``.
LAWS = Registry("law")
