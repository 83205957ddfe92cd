"""Typed access to one table of a scenario document: every read validated, named by its key path, and recorded."""
from __future__ import annotations

import difflib
import math

from ..errors import ScenarioFileError
from .expressions import ExpressionSyntaxError, parse_number

__all__ = ["Table", "REQUIRED"]

#: Marker of a key without default.
REQUIRED = object()


def _near(name: str, candidates) -> str | None:
    """The candidate ``name`` was most likely meant as (same letters in another case, or a
    close spelling), or None."""
    candidates = [c for c in candidates if isinstance(c, str)]
    same = [c for c in candidates if c.lower() == name.lower()]
    close = same or difflib.get_close_matches(name, candidates, n=1, cutoff=0.7)
    return close[0] if close else None


def _type_name(value) -> str:
    return {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}.get(type(value), type(value).__name__)


class Table:
    """A table of the document at ``key``; getters validate, fill defaults and record the value.

    What a getter returns is stored in :attr:`resolved` under its name (sub-tables when
    :meth:`finish` runs); :meth:`finish` refuses keys that no getter asked for, so the keys a
    table allows are exactly those its reader reads.
    """

    def __init__(self, data, key: str = ""):
        if not isinstance(data, dict):
            raise ScenarioFileError(key, f"must be a table, got {_type_name(data)}")
        self.data, self.key = data, key
        self.resolved, self._asked, self._children = {}, [], []

    def path(self, name) -> str:
        if isinstance(name, int):
            return f"{self.key}[{name}]"
        return f"{self.key}.{name}" if self.key else name

    def error(self, name, message: str) -> ScenarioFileError:
        return ScenarioFileError(self.path(name) if name is not None else self.key, message)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default=REQUIRED):
        """The value as written (or ``default``), not recorded."""
        if name not in self._asked:
            self._asked.append(name)
        if name not in self.data:
            if default is REQUIRED:
                typo = _near(name, [k for k in self.data if k not in self._asked])
                hint = f"; the file has {typo!r}, which is not a key here: a misspelling of {name!r}?" if typo else ""
                raise self.error(name, f"missing (required){hint}")
            return default
        return self.data[name]

    def keep(self, name: str, value):
        """Record ``value`` as the resolved entry ``name`` (None: left out)."""
        if value is not None:
            self.resolved[name] = value
        return value

    # --- scalars ------------------------------------------------------------------------

    def number(self, name, default=REQUIRED, *, positive=False, nonnegative=False):
        value = self.raw(name, default)
        if value is None:
            return None
        number = self._number(name, value)
        if positive and not number > 0:
            raise self.error(name, f"must be > 0, got {value!r}")
        if nonnegative and not number >= 0:
            raise self.error(name, f"must be >= 0, got {value!r}")
        return self.keep(name, number)

    def integer(self, name, default=REQUIRED, *, minimum=None):
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_type_name(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        return self.keep(name, value)

    def string(self, name, default=REQUIRED, *, choices=None, identifier=False):
        value = self.raw(name, default)
        if value is None:
            return None
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_type_name(value)} {value!r}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {', '.join(map(repr, choices))}, got {value!r}")
        if identifier and not (value.isidentifier() and value.isascii()):
            raise self.error(name, f"must be a C identifier (letters, digits, _), got {value!r}")
        return self.keep(name, value)

    def boolean(self, name, default=REQUIRED):
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_type_name(value)} {value!r}")
        return self.keep(name, value)

    # --- arrays -------------------------------------------------------------------------

    def numbers(self, name, default=REQUIRED, *, size=None, scalar=False, positive=False,
                nonnegative=False):
        """A list of numbers (each a number or constant expression such as ``"pi/2"``);
        ``scalar``: a single number is accepted too and kept as one."""
        value = self.raw(name, default)
        if value is None:
            return None
        if scalar and not isinstance(value, list):
            return self.number(name, default, positive=positive, nonnegative=nonnegative)
        if not isinstance(value, list):
            raise self.error(name, f"must be an array of numbers, got {_type_name(value)} {value!r}")
        if size is not None and len(value) != size:
            raise self.error(name, f"must have {size} entries, got {len(value)}")
        numbers = []
        for i, v in enumerate(value):
            where = f"{name}[{i}]"
            number = self._number(where, v)
            if positive and not number > 0:
                raise self.error(where, f"must be > 0, got {v!r}")
            if nonnegative and not number >= 0:
                raise self.error(where, f"must be >= 0, got {v!r}")
            numbers.append(number)
        return self.keep(name, numbers)

    def strings(self, name, default=REQUIRED):
        value = self.raw(name, default)
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"must be an array of strings, got {value!r}")
        return self.keep(name, list(value))

    # --- tables -------------------------------------------------------------------------

    def table(self, name, default=REQUIRED) -> "Table":
        """A sub-table, recorded in :attr:`resolved` when this table finishes."""
        value = self.raw(name, default)
        child = Table(value, self.path(name))
        self._children.append((name, child))
        return child

    def tables(self, name, default=REQUIRED) -> list:
        """An array of tables (``[[name]]`` or an array of inline tables)."""
        value = self.raw(name, default)
        if not isinstance(value, list):
            raise self.error(name, f"must be an array of tables, got {_type_name(value)}")
        children = [Table(v, f"{self.path(name)}[{i}]") for i, v in enumerate(value)]
        self._children.append((name, children))
        return children

    def finish(self) -> dict:
        """Refuse keys no getter asked for; return the resolved table (defaults filled in)."""
        unknown = [k for k in self.data if k not in self._asked]
        if unknown:
            allowed = ", ".join(self._asked) or "none"
            meant = _near(unknown[0], [k for k in self._asked if k not in self.data])
            hint = f"did you mean {meant!r}? " if meant else ""
            raise self.error(unknown[0], f"unknown key ({hint}allowed here: {allowed})")
        for name, child in self._children:
            self.resolved[name] = [c.finish() for c in child] if isinstance(child, list) else child.finish()
        return self.resolved

    # --- helpers ------------------------------------------------------------------------

    def _number(self, name, value) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise self.error(name, f"must be a number, got {_type_name(value)} {value!r}")
        try:
            number = parse_number(value)
        except ExpressionSyntaxError as exc:
            raise self.error(name, str(exc)) from None
        if not math.isfinite(number):
            raise self.error(name, f"must be finite, got {value!r}")
        return number
