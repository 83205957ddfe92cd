"""The documentation's claims run: the README's shape and wording, every Python block of the
documentation pages (in order, one namespace per page), the shell commands the README names."""
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").rglob("*.md")
               if "```python" in p.read_text())
INTERNAL = re.compile(r"issue \d+|this round|another session|in this session", re.IGNORECASE)


def test_the_readme_is_short_and_has_no_internal_wording():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    assert not INTERNAL.search(readme)
    for link in re.findall(r"\]\(([^)#]+)\)", readme):  # every relative link points at a file
        if "://" not in link:
            assert (ROOT / link).exists(), link
    for command in ("make run", "make test", "make docs", "make test-quick"):
        target = command.split()[1]
        assert re.search(rf"^{re.escape(target)}:", (ROOT / "Makefile").read_text(), re.MULTILINE), command


def test_the_documentation_has_no_internal_wording():
    for page in (ROOT / "docs").rglob("*.md"):
        assert not INTERNAL.search(page.read_text()), page


def run_blocks(page, namespace):
    for block in re.findall(r"```python\n(.*?)```", (ROOT / page).read_text(), flags=re.S):
        exec(compile(block, page, "exec"), namespace)
    return namespace


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    """The namespace of docs/getting_started.md, which the other pages continue (``robot``,
    ``outputs``, ``controller``, ``cc``, …)."""
    import os

    work = tmp_path_factory.mktemp("tour")
    old = os.getcwd()
    os.environ["MM_CASADI_BUILD_DIR"] = str(work / "builds")
    os.chdir(work)
    try:
        return run_blocks("docs/getting_started.md", {})
    finally:
        os.chdir(old)


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in PAGES if p != "docs/getting_started.md"])
def test_documentation_python_blocks_run(page, tour, tmp_path, monkeypatch):
    """Each page's blocks, in order, after the getting-started tour they continue."""
    monkeypatch.setenv("MM_CASADI_BUILD_DIR", str(tmp_path / "builds"))
    monkeypatch.chdir(tmp_path)  # blocks may save files
    assert run_blocks(page, dict(tour))


def test_the_sampled_data_bound_in_the_docs_is_the_jury_bound():
    """The docs' claim: without delay, the held law is stable for ``T_s < min(2/K_d, 2 K_d/K_p)``."""
    from mm_casadi import sampled

    text = (ROOT / "docs" / "how-to" / "sampled_data.md").read_text()
    assert "min(2/K_d, 2 K_d/K_p)" in text
    for Kp, Kd in ((100.0, 100.0), (100.0, 5.0), (400.0, 40.0)):
        assert sampled.largest_stable_period(Kp, Kd) == pytest.approx(min(2 / Kd, 2 * Kd / Kp), rel=1e-6)
    assert np.isfinite(sampled.largest_stable_period(100.0, 5.0))
