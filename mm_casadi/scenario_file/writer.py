"""Write a resolved scenario document (TOML, or JSON) that the reader loads back."""
from __future__ import annotations

import json
from pathlib import Path

from .._version import __version__

__all__ = ["write_document"]


def write_document(document: dict, path) -> None:
    """Write a resolved document as TOML (JSON for a ``.json`` name) that :func:`load_scenario` reads back."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        path.write_text(json.dumps(document, indent=2) + "\n")
        return
    import tomli_w

    header = (f"# Resolved scenario, written by mm_casadi {__version__}: every default filled in, the initial\n"
              f"# state explicit. `mm-casadi simulate --scenario {path.name}` reproduces the run.\n\n")
    path.write_text(header + tomli_w.dumps(document))
