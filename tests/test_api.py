"""The public API: a top level written by hand, the old names deprecated with their new place,
the version written once, and every public function's parameters documented (in the style of
python-control's docstring test)."""
import inspect
import re
import warnings
from importlib import metadata
from pathlib import Path

import pytest

import mm_casadi as mm

ROOT = Path(__file__).resolve().parent.parent


def test_the_top_level_is_a_short_deliberate_list():
    assert 40 <= len(mm.__all__) <= 70 and len(set(mm.__all__)) == len(mm.__all__)
    for name in mm.__all__:
        assert not inspect.ismodule(getattr(mm, name)), name
    internal = {"as_batch", "rk4_step", "spd_solve", "strict_json", "key_line", "rot_x", "as_vector", "frame_indices"}
    assert not internal & set(mm.__all__)
    assert set(dir(mm)) >= set(mm.__all__) | {"optimize", "regularity", "codegen", "scenario_file", "plots"}
    assert mm.optimize.choose_gains and mm.codegen.generate and mm.regularity.sweep_joint_space


@pytest.mark.parametrize("name, home", [("rk4_step", "loops"), ("hurwitz_gains", "error_dynamics"),
                                        ("strict_json", "results"), ("rot_x", "bodies"),
                                        ("choose_gains", "optimize"), ("key_line", "scenario_file")])
def test_a_name_that_left_the_top_level_still_resolves_with_its_new_place(name, home):
    with pytest.warns(DeprecationWarning, match=rf"mm_casadi\.{name} is not in the top-level API since 0\.2\.0: "
                                                rf"use mm_casadi\.{home}\.{name}"):
        value = getattr(mm, name)
    assert value is getattr(__import__(f"mm_casadi.{home}", fromlist=[name]), name)


def test_an_unknown_name_is_an_attribute_error():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(AttributeError, match="no attribute 'paper_robott'"):
            mm.paper_robott  # noqa: B018


def test_the_version_is_written_once():
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert not re.search(r'^version\s*=\s*"', pyproject, re.MULTILINE) and 'attr = "mm_casadi._version.__version__"' in pyproject
    assert metadata.version("mm_casadi") == mm.__version__  # the installed metadata reads it
    assert f"## {mm.__version__}" in (ROOT / "CHANGELOG.md").read_text()


def documented_parameters(doc: str, sections=("Parameters", "Other Parameters")) -> set:
    """Names in numpydoc ``sections`` (``a, b : type`` lines at the section's indent)."""
    lines = inspect.cleandoc(doc or "").splitlines()
    names, inside = set(), False
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and line.strip() in sections \
                and set(lines[i + 1].strip()) == {"-"}:
            inside = True
            continue
        if inside and i > 0 and set(line.strip()) == {"-"}:
            continue
        if inside and line and not line.startswith(" ") and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            inside = False  # the next section
        if inside and line and not line.startswith(" "):
            head = line.split(" : ")[0]
            names |= {n.strip().lstrip("*") for n in head.split(",")}
    return names


def public_callables():
    for name in mm.__all__:
        value = getattr(mm, name)
        if inspect.isclass(value) and issubclass(value, Exception):
            continue
        if inspect.isfunction(value) or inspect.isclass(value):
            yield name, value


@pytest.mark.parametrize("name, value", list(public_callables()), ids=[n for n, _ in public_callables()])
def test_every_public_parameter_is_documented(name, value):
    """Each parameter of a top-level function (or of a class's constructor) has its entry in the
    numpydoc ``Parameters`` section of the docstring (for a class, of its docstring, where a
    dataclass's fields may be its ``Attributes``)."""
    assert value.__doc__, f"{name} has no docstring"
    target = value.__init__ if inspect.isclass(value) else value
    try:
        signature = inspect.signature(target)
    except (TypeError, ValueError):
        pytest.skip("no signature")
    wanted = {p.name for p in signature.parameters.values()
              if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    if inspect.isclass(value) and target is object.__init__:
        wanted = set()
    documented = documented_parameters(value.__doc__, ("Parameters", "Other Parameters", "Attributes")
                                       if inspect.isclass(value) else ("Parameters", "Other Parameters"))
    missing = sorted(wanted - documented)
    assert not missing, f"{name}: parameters without an entry in its docstring: {missing}"
