"""Scenario files: read TOML or JSON (errors with the file's line), apply overrides, load a run, write the resolved document."""
from __future__ import annotations

import json
import re
import sys
from importlib import resources
from pathlib import Path

from ..errors import ScenarioFileError
from .build import ScenarioRun, build_run
from .schema import resolve_document
from .writer import write_document

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["load_scenario", "load_document", "read_document", "write_document", "key_line", "PAPER_SCENARIO"]

#: The paper's scenario as a file (what ``mm-casadi simulate`` runs without ``--scenario``).
PAPER_SCENARIO = resources.files("mm_casadi") / "data" / "paper.toml"

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_\-. ]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-.]+)\s*=")


def _tokens(key: str) -> list:
    """``"arm.joints[1].mass"`` -> ``["arm", "joints", 1, "mass"]``."""
    tokens = []
    for name, index in re.findall(r"([^.\[\]]+)|\[(\d+)\]", key):
        tokens.append(int(index) if index else name)
    return tokens


def key_line(text: str, key: str) -> int | None:
    """Line (1-based) of a TOML document where ``key`` (or its nearest enclosing key) is written."""
    want, counts, prefix, best = _tokens(key), {}, [], (0, None)
    for number, line in enumerate(text.splitlines(), 1):
        header = _HEADER.match(line)
        if header:
            names = [n.strip() for n in header.group(2).split(".")]
            if header.group(1) == "[[":
                counts[tuple(names)] = counts.get(tuple(names), -1) + 1
                names = names + [counts[tuple(names)]]
            prefix = path = names
        elif _KEY.match(line):
            path = prefix + _KEY.match(line).group(1).split(".")
        else:
            continue
        if want[:len(path)] == path and len(path) > best[0]:
            best = (len(path), number)
    return best[1]


def read_document(path) -> tuple:
    """``(document, text)`` of a TOML (or ``.json``) scenario file.

    Raises
    ------
    ScenarioFileError
        The file cannot be read or does not parse (with the parser's line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioFileError("", f"cannot read the scenario file: {exc}", path) from None
    if path.suffix.lower() == ".json":
        try:
            document = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ScenarioFileError("", f"invalid JSON: {exc.msg} (column {exc.colno})", path, exc.lineno) from None
    else:
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            found = re.search(r"line (\d+)", str(exc))
            raise ScenarioFileError("", f"invalid TOML: {exc}", path, int(found.group(1)) if found else None) from None
    if not isinstance(document, dict):
        raise ScenarioFileError("", "the document must be a table of sections", path)
    return document, text


def _override(document: dict, overrides: dict) -> dict:
    """A copy of ``document`` with ``{"run.t_final": 2.0, ...}`` set (tables created as needed)."""
    document = json.loads(json.dumps(document))  # a deep copy of plain data
    for key, value in overrides.items():
        *tables, last = key.split(".")
        node = document
        for name in tables:
            node = node.setdefault(name, {})
            if not isinstance(node, dict):
                raise ScenarioFileError(name, "must be a table")
        node[last] = value
    return document


def load_document(document: dict, base_dir=".", overrides: dict | None = None, source: str = "",
                  text: str = "", origins: dict | None = None) -> ScenarioRun:
    """A :class:`ScenarioRun` from a document given as data (what :func:`load_scenario` reads).

    ``overrides`` sets keys by path before anything is checked (``{"controller.Kp": 50}``);
    ``origins`` names where an override came from (``{"controller.Kp": "--kp"}``), for messages.
    """
    overrides, origins = overrides or {}, origins or {}
    try:
        return build_run(resolve_document(_override(document, overrides), base_dir), source)
    except ScenarioFileError as exc:
        origin = next((o for k, o in origins.items() if exc.key == k or exc.key.startswith(k + "[")), None)
        if origin:
            raise ScenarioFileError(exc.key, f"{exc.reason} (set by {origin})", source) from None
        line = exc.line or (key_line(text, exc.key) if text and exc.key else None)
        raise ScenarioFileError(exc.key, exc.reason, source or exc.path, line) from None


def load_scenario(path=None, overrides: dict | None = None, origins: dict | None = None) -> ScenarioRun:
    """Read, check and build a scenario file (TOML, or JSON for ``.json``).

    Parameters
    ----------
    path : path, optional
        The file; by default the paper's scenario (:data:`PAPER_SCENARIO`).
    overrides : dict, optional
        Values by key path that replace the file's (``{"run.t_final": 2.0}``), e.g. from the
        command line.
    origins : dict, optional
        The source of each override by key path (``{"run.t_final": "--t-final"}``), for messages.

    Returns
    -------
    ScenarioRun
        The experiment, its run options and the resolved document.

    Raises
    ------
    ScenarioFileError
        Anything wrong with the file, naming the key path and, where known, the line.
    """
    path = Path(str(PAPER_SCENARIO) if path is None else path)
    document, text = read_document(path)
    # relative names are relative to the file itself (a symlinked example finds its URDF)
    return load_document(document, path.resolve().parent, overrides, str(path),
                         text if path.suffix.lower() != ".json" else "", origins)


