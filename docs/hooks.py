"""MkDocs hooks: pages generated from the repository at build time.

``<!-- benchmarks/results.json -->`` becomes the benchmark table of the last ``make bench``
(``benchmarks/run.py``'s own renderer), and ``<!-- scenario reference -->`` the reference of every
scenario-file key: the reader itself is observed while it resolves the shipped examples, so the
table lists exactly the keys, defaults and choices the code reads.
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Units of the keys whose unit the reader does not know (SI; "per entry" for vectors of mixed units).
UNITS = {
    "t_final": "s", "dt": "s", "rtol": "1", "atol": "1", "control_period": "s", "delay": "samples",
    "noise_std": "SI per state", "output_dt": "s", "fps": "1/s", "Kp": "1/s^2", "Kd": "1/s", "Ki": "1/s^3",
    "K0": "1/s^3", "K1": "1/s^2", "K2": "1/s", "a": "m", "b": "m", "b_f": "m", "r": "m", "r_f": "m",
    "l2": "m", "l3": "m", "d": "m", "d_c": "m", "L": "m", "R_w": "m", "mount": "m", "mount_rpy": "rad",
    "tool": "m", "com": "m", "theta": "rad", "alpha": "rad", "beta_max": "rad", "g": "m/s^2",
    "q": "m or rad per coordinate", "z": "SI per velocity", "pose": "m, m, rad", "arm_seed": "m or rad",
    "times": "s", "values": "SI per output", "torque_limits": "N m or N per input", "platform": "m",
    "arm": "m", "resolution": "samples", "offset": "m", "angle": "rad",
}


def _unit(key: str, kind: str) -> str:
    if kind == "table" or kind == "array of tables":
        return ""
    if key in UNITS:
        return UNITS[key]
    if key == "mass" or key.startswith("m_") or (key[:1] == "m" and key[1:].isdigit()):
        return "kg"
    if key == "inertia" or key.startswith("I_") or (key[:1] == "I" and key[1:].isdigit()):
        return "kg m^2"
    return ""


def _run_module():
    spec = importlib.util.spec_from_file_location("mm_bench_run", ROOT / "benchmarks" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def benchmark_table() -> str:
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    return _run_module().readme_table(results)


def _kind(value) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, dict):
        return "table"
    if isinstance(value, list):
        return "array of tables" if value and all(isinstance(v, dict) for v in value) else "array"
    return type(value).__name__


def scenario_reference() -> str:
    """Every (section, key) the reader asks for while resolving the examples, with the default
    it passes (or "required") and a value from an example."""
    import re

    from mm_casadi.scenario_file import reader, resolve_document
    from mm_casadi.scenario_file.files import read_document

    seen = {}  # (section, key) -> {"default": ..., "example": ...}
    original = reader.Table.raw

    def raw(self, name, default=reader.REQUIRED):
        section = re.sub(r"\[\d+\]", "[]", self.key) or "(top level)"
        entry = seen.setdefault((section, name), {"default": default, "example": None})
        value = original(self, name, default)
        if entry["example"] is None and name in self.data:
            entry["example"] = self.data[name]
        return value

    reader.Table.raw = raw
    try:
        for path in sorted((ROOT / "examples").glob("*.toml")) + [ROOT / "mm_casadi" / "data" / "paper.toml"]:
            document, _ = read_document(path)
            resolve_document(document, path.resolve().parent)  # examples/ links to packaged files
    finally:
        reader.Table.raw = original

    def shown(value) -> str:
        if value is reader.REQUIRED:
            return "required"
        if value is None:
            return "—"
        text = json.dumps(value, ensure_ascii=False)
        return f"`{text if len(text) <= 60 else text[:57] + '…'}`"

    lines, current = [], None
    for (section, key), entry in sorted(seen.items(), key=lambda item: (item[0][0] != "(top level)", item[0])):
        if section != current:
            current = section
            lines += ["", f"### `{section}`", "", "| key | type | unit | default | example |", "|---|---|---|---|---|"]
        value = entry["example"] if entry["example"] is not None else entry["default"]
        kind = _kind(value) if value is not reader.REQUIRED and value is not None else ""
        lines.append(f"| `{key}` | {kind} | {_unit(key, kind)} | {shown(entry['default'])} | "
                     f"{shown(entry['example'])} |")
    return "\n".join(lines) + "\n"


#: Pages written elsewhere that join the "Explanation" section when they exist.
OPTIONAL_EXPLANATION = {"The platform classes": "explanation/platform_classes.md"}


def on_config(config):
    for section in config["nav"]:
        if isinstance(section, dict) and "Explanation" in section:
            present = {next(iter(entry.values())) for entry in section["Explanation"]}
            for title, page in OPTIONAL_EXPLANATION.items():
                if (ROOT / "docs" / page).is_file() and page not in present:
                    section["Explanation"].append({title: page})
    return config


def on_page_markdown(markdown, page, config, files):
    if "<!-- benchmarks/results.json -->" in markdown:
        markdown = markdown.replace("<!-- benchmarks/results.json -->", benchmark_table())
    if "<!-- CHANGELOG.md -->" in markdown:
        markdown = markdown.replace("<!-- CHANGELOG.md -->", (ROOT / "CHANGELOG.md").read_text())
    if "<!-- scenario reference -->" in markdown:
        markdown = markdown.replace("<!-- scenario reference -->", scenario_reference())
    return markdown
