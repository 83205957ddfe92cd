"""The command line and the notebooks, run as a user would run them."""
import json
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

import mm_casadi as mm
from mm_casadi.cli import main

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def test_cli_simulate_writes_csv_figures_summary(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "2", "--kp", "100", "--kd", "100"]) == 0
    for i in range(2, 9):
        assert (tmp_path / f"fig{i}.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["max_deviation_from_closed_form"] < 1e-8 and summary["completed"]
    data = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    assert data.size == 2001 and data["det_Phi_m"].min() < 0
    ref = mm.closed_form_error([0.2, 0.3, -0.3, 0.6, 0.0], [-2.0, 0, 0, 0, 0], 100, 100, data["t"])
    np.testing.assert_allclose(data["e1"], ref[:, 0], atol=1e-8)
    assert "closed form" in capsys.readouterr().out


def test_cli_rejects_bad_options_with_a_message(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--kd", "1,2"]) == 2
    assert "Kd" in capsys.readouterr().err
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "-1", "--no-figures"]) == 2
    with pytest.raises(SystemExit):
        main(["simulate", "--out", str(tmp_path), "--kp", "abc"])


def test_cli_codegen_writes_current_sources_and_a_parametric_variant(tmp_path, capsys):
    assert main(["codegen", "--out", str(tmp_path)]) == 0
    committed = NOTEBOOKS.parent / "codegen" / "rtr_unicycle.c"
    assert (tmp_path / "rtr_unicycle.c").read_bytes() == committed.read_bytes()
    assert main(["codegen", "--out", str(tmp_path / "p"), "--parametric"]) == 0
    interface = json.loads((tmp_path / "p" / "rtr_unicycle_interface.json").read_text())
    assert interface["variant"] == "parametric" and "payload_mass" in interface["parameters"]["names"]


def test_cli_simulate_exits_3_on_a_singular_motion_after_writing_it(tmp_path, capsys):
    # gains so weak that the arm reaches θ3 = 0: pre-flight refuses them (exit 2); without it
    # the run stops early (exit 3) and the CSV has what it did
    weak = ["simulate", "--out", str(tmp_path), "--kp", "1", "--kd", "0.1", "--t-final", "3", "--no-figures"]
    assert main(weak) == 2 and "out of the arm's reach at t = 2.2" in capsys.readouterr().err
    assert main(weak + ["--no-preflight"]) == 3
    assert "stopped early" in capsys.readouterr().err
    data = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["completed"] and 1 < data.size < 3001
    assert abs(data["t"][-1] + 1e-3 - summary["event"]["time"]) < 1e-9


def test_cli_sweep_writes_npz_and_heat_maps(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path), "--resolution", "41"]) == 0
    sweep = mm.SweepResult.load(tmp_path / "sweep.npz")
    plane = mm.SweepResult.load(tmp_path / "sweep.npz", prefix="platform_")
    with np.load(tmp_path / "sweep.npz") as data:
        assert {"theta1", "theta3", "det_Phi_m", "det_Phi_r", "platform_x_p"} <= set(data.files)
    P = mm.RobotParameters()
    T1, T3 = np.meshgrid(sweep.axes["theta1"], sweep.axes["theta3"], indexing="ij")
    np.testing.assert_allclose(sweep.det_Phi_m, -(2 / P.b) * ((P.l2 + P.l3 * np.cos(T3)) * np.cos(T1) + P.a),
                               atol=1e-12)
    signs = np.sign(plane.det_Phi_m[plane.reachable])
    assert (signs > 0).any() and (signs < 0).any()  # front and back halves of the workspace
    assert (tmp_path / "sweep_joint.png").stat().st_size > 10_000
    assert (tmp_path / "sweep_platform.png").stat().st_size > 10_000
    assert main(["sweep", "--out", str(tmp_path), "--resolution", "1"]) == 2
    assert "resolution" in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")))
def test_notebook_executes(name, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors


def test_readme_python_examples_run(tmp_path, monkeypatch):
    """The README's Python blocks, in order, in one namespace (builds into a temporary dir)."""
    import re

    monkeypatch.setenv("MM_CASADI_BUILD_DIR", str(tmp_path))
    readme = (NOTEBOOKS.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert len(blocks) >= 3
    namespace = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert np.abs(namespace["result"].e - namespace["result"].closed_form(100, 100)).max() < 1e-8
    assert namespace["U"].shape == (namespace["run"].t.size, 5)
    assert namespace["report"].regular
