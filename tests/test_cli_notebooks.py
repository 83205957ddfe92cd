"""The command line and the notebooks, run as a user would run them."""
import json
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

import mm_casadi as mm
from mm_casadi.cli import main
from conftest import CASADI_IS_PINNED

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def strict_json(path):
    """JSON as a browser's ``JSON.parse`` reads it: NaN and Infinity are errors."""
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")
    return json.loads(Path(path).read_text(), parse_constant=refuse)


@pytest.mark.slow
def test_cli_simulate_writes_csv_figures_summary(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "2", "--kp", "100", "--kd", "100"]) == 0
    for i in range(2, 9):
        assert (tmp_path / f"fig{i}.png").stat().st_size > 10_000
    summary = strict_json(tmp_path / "summary.json")
    assert summary["max_deviation_from_closed_form"] < 1e-8 and summary["completed"]
    assert summary["t_final"] == summary["t_reached"] == 2.0
    assert summary["output_labels"] == ["X", "Y", "x_p", "y_p", "z_p"]
    assert summary["input_labels"] == ["tau_R", "tau_L", "tau_1", "f_2", "tau_3"]
    data = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    assert data.size == 2001 and data["det_Phi_m"].min() < 0
    assert list(data.dtype.names) == summary["csv_columns"]
    ref = mm.closed_form_error([0.2, 0.3, -0.3, 0.6, 0.0], [-2.0, 0, 0, 0, 0], 100, 100, data["t"])
    np.testing.assert_allclose(data["e1"], ref[:, 0], atol=1e-8)
    out = capsys.readouterr().out
    assert "closed form" in out and "x_p " in out and "y1" not in out


@pytest.mark.parametrize("options, message", [
    (["--kd", "1,2"], "controller.Kd: needs 1 or 5 values (one per output X, Y, x_p, y_p, z_p), got 2 (set by --kd)"),
    (["--t-final", "0.0105"], "--t-final (0.0105 s) must be a whole multiple of run.dt (0.001 s)"),
    (["--t-final", "1", "--dt", "0.3"], "--t-final (1 s) must be a whole multiple of --dt (0.3 s)"),
])
def test_cli_rejects_bad_option_combinations_naming_the_option(tmp_path, capsys, options, message):
    assert main(["simulate", "--out", str(tmp_path), "--no-figures", *options]) == 2
    err = capsys.readouterr().err
    assert message in err and "t_final (" not in err and "Traceback" not in err


@pytest.mark.parametrize("options, message", [
    (["--kp", "abc"], "argument --kp: a gain must be a number, got 'abc'"),
    (["--kd", "1,-2"], "argument --kd: a gain must be a finite number > 0"),
    (["--kp", "nan"], "argument --kp: a gain must be a finite number > 0"),
    (["--t-final", "-1"], "argument --t-final: the value must be a finite number > 0"),
    (["--dt", "0"], "argument --dt: the value must be a finite number > 0"),
    (["--dpi", "inf"], "argument --dpi"),
    (["--format", "gif"], "argument --format: invalid choice"),
])
def test_cli_refuses_bad_values_at_parse_time_naming_the_option(tmp_path, capsys, options, message):
    assert main(["simulate", "--out", str(tmp_path), *options]) == 2
    err = capsys.readouterr().err
    assert message in err and "_gains" not in err and "Traceback" not in err


def test_cli_warnings_read_as_messages_not_source_lines(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--kp", "100", "--kd", "10", "--t-final", "0.1",
                 "--torque-scale", "10", "--no-figures"]) == 0  # complex error poles: overshoot, warned about
    # (|f_2| passes the preset's 50 N at 0.094 s and 100 N at 0.1 s: the limits widened)
    err = capsys.readouterr().err
    assert "mm-casadi simulate: warning: " in err and "overshoot" in err
    assert ".py:" not in err and "Warning:" not in err


def unwritable_directory(tmp_path):
    """A path no one can create, root included (the kernel refuses a directory in /proc)."""
    return "/proc/mm_casadi_no_such_dir" if Path("/proc/self").exists() else None


@pytest.mark.parametrize("command", ["simulate", "codegen", "sweep", "gallery"])
@pytest.mark.parametrize("case", ["a file", "a file's child", "unwritable"])
def test_cli_checks_the_output_directory_before_any_work(tmp_path, capsys, monkeypatch, command, case):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory")
    out = {"a file": str(a_file), "a file's child": str(a_file / "out"),
           "unwritable": unwritable_directory(tmp_path)}[case]
    if out is None:
        pytest.skip("no /proc here")
    import mm_casadi.gallery
    import mm_casadi.scenario_file

    def no_work(*args, **kwargs):
        raise AssertionError("work started before the output directory was checked")
    monkeypatch.setattr(mm_casadi.scenario_file, "load_scenario", no_work)
    monkeypatch.setattr(mm_casadi.gallery, "gallery_scenarios", no_work)
    assert main([command, "--out", out]) == 2
    err = capsys.readouterr().err
    assert "argument --out: " in err and out in err and "Traceback" not in err


@pytest.mark.slow
def test_cli_help_version_and_python_dash_m(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # argparse wraps at hyphens ("variable-\nstep") on narrow terminals
    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    assert "``" not in top and ":func:" not in top and "simulate" in top and "sweep" in top
    assert main(["simulate", "--help"]) == 0
    sim = " ".join(capsys.readouterr().out.split())  # whatever the terminal's width
    for default in ("the paper's 10)", "the paper's 100)", "the paper's cvodes)", "the paper's 0.001)",
                    "(default: png)", "(default: 110)", "(default: 20.0)"):
        assert default in sim
    assert "variable-step" in sim  # --method is explained
    from importlib.metadata import version

    done = subprocess.run([sys.executable, "-m", "mm_casadi", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.split()[:2] == ["mm-casadi", version("mm_casadi")]
    assert mm.__version__ == version("mm_casadi")


@pytest.mark.slow
def test_cli_writes_the_requested_format_and_resolution(tmp_path):
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "0.2", "--format", "svg"]) == 0
    assert (tmp_path / "fig2.svg").read_text().lstrip().startswith("<?xml")
    assert not list(tmp_path.glob("*.png"))
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "0.2", "--dpi", "50"]) == 0
    import matplotlib.pyplot as plt

    assert plt.imread(tmp_path / "fig2.png").shape[:2] == (170, 300)  # figsize (6, 3.4) in at 50 dpi
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "0.2", "--format", "pdf"]) == 0
    assert (tmp_path / "fig8.pdf").read_bytes()[:5] == b"%PDF-"


def test_cli_codegen_writes_current_sources_and_a_parametric_variant(tmp_path, capsys):
    assert main(["codegen", "--out", str(tmp_path)]) == 0
    committed = NOTEBOOKS.parent / "codegen" / "rtr_unicycle.c"
    if CASADI_IS_PINNED:  # byte-equal to the committed C under the CasADi that generated it
        assert (tmp_path / "rtr_unicycle.c").read_bytes() == committed.read_bytes()
    assert main(["codegen", "--out", str(tmp_path / "p"), "--parametric"]) == 0
    interface = json.loads((tmp_path / "p" / "rtr_unicycle_interface.json").read_text())
    assert interface["variant"] == "parametric" and "payload_mass" in interface["parameters"]["names"]


@pytest.mark.slow
def test_cli_simulate_exits_3_on_a_singular_motion_after_writing_it(tmp_path, capsys):
    # gains so weak that the arm reaches θ3 = 0: pre-flight refuses them (exit 2); without it
    # the run stops early (exit 3) and the CSV has what it did
    weak = ["simulate", "--out", str(tmp_path), "--kp", "1", "--kd", "0.1", "--t-final", "3", "--no-figures"]
    assert main(weak) == 2 and "out of the arm's reach at t = 2.2" in capsys.readouterr().err
    assert main(weak + ["--no-preflight"]) == 3
    assert "stopped early" in capsys.readouterr().err
    data = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    summary = strict_json(tmp_path / "summary.json")  # the event's NaN margin is written as null
    assert not summary["completed"] and 1 < data.size < 3001
    assert summary["t_final"] == 3.0 and summary["t_reached"] == pytest.approx(data["t"][-1], abs=1e-12)
    assert abs(data["t"][-1] + 1e-3 - summary["event"]["time"]) < 1e-9


@pytest.mark.slow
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
    assert "argument --resolution: the resolution must be >= 2" in capsys.readouterr().err


def images(cell) -> int:
    return sum("image/png" in output.get("data", {}) for output in cell.get("outputs", []))


#: Notebooks executed in a light variant: this code runs after their cell tagged "parameters"
#: (papermill's convention): fewer tasks, shorter horizons, coarser grids. The full runs' claims
#: are slow tests of their own (test_optimize: every demo's plan, the chosen gains and start, the
#: design; test_limited, test_robustness, test_gallery: the policies, the mismatches, the robots).
LIGHT = {"optimisation.ipynb": "DEMOS, HEADINGS, GRID = (), 2, 5",
         "limits.ipynb": "T_PAPER, T_WHOLE, T_MISMATCH, T_REST = 0.4, 0.25, 1.0, 0.5",
         "robot_gallery.ipynb": "HORIZON, PLANE, ANGLES = 0.5, (15, 13), 19",
         "robustness.ipynb": "T_FINAL = 1.0",
         "steerable_platforms.ipynb": 'OVERRIDES = {"run.t_final": 1.0}'}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")))
def test_notebook_executes(name, monkeypatch):
    """Each notebook runs as in Jupyter (inline figures) without errors, and is stored with
    its outputs (``make notebooks``) so that a reader browsing it sees them."""
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    stored = nbformat.read(NOTEBOOKS / name, as_version=4)
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    if name in LIGHT:
        at = [i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", [])]
        assert len(at) == 1, "one cell tagged 'parameters'"
        nb.cells.insert(at[0] + 1, nbformat.v4.new_code_cell(LIGHT[name]))
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    if name in LIGHT:
        del nb.cells[at[0] + 1]
    code = [(old, new) for old, new in zip(stored.cells, nb.cells) if new.cell_type == "code"]
    assert not [o for _, c in code for o in c.outputs if o.output_type == "error"]
    for old, new in code:  # stored executed: every cell that shows something has it stored
        assert old.execution_count is not None, old.source[:60]
        if name in LIGHT:  # fewer tasks: what the light run shows, the stored (full) run shows too
            assert old.outputs or not new.outputs, old.source[:60]
            continue
        assert bool(old.outputs) == bool(new.outputs) and images(old) == images(new), old.source[:60]
    if name == "paper_reproduction.ipynb":  # each figure once, in its own section
        shown = {c.source.splitlines()[0]: images(c) for _, c in code}
        assert [n for line, n in shown.items() if line.startswith("figures = ")] == [5]
        assert shown['display(figures["fig7"])'] == 2
        assert sum(images(c) for _, c in code) == 8  # Figs. 2-8 and the heading


@pytest.mark.slow
def test_readme_python_examples_run(tmp_path, monkeypatch):
    """The README's Python blocks, in order, in one namespace (builds into a temporary dir)."""
    import re

    monkeypatch.setenv("MM_CASADI_BUILD_DIR", str(tmp_path))
    monkeypatch.chdir(tmp_path)  # the examples save files
    readme = (NOTEBOOKS.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert len(blocks) >= 1
    namespace = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert np.abs(namespace["result"].e - namespace["result"].closed_form(100, 100)).max() < 1e-8
    q0, trajectory = namespace["q0"], namespace["trajectory"]
    np.testing.assert_allclose(namespace["compiled"].torque(q0, np.zeros(5), *trajectory(0.0)),
                               namespace["controller"].torque(q0, np.zeros(5), *trajectory(0.0)), rtol=1e-12)


def test_help_of_the_package_shows_its_entry_points():
    import pydoc

    text = pydoc.render_doc(mm, renderer=pydoc.plaintext)
    for name in ("paper_robot", "mazur_outputs", "DecouplingController", "simulate", "SimulationResult",
                 "DesiredTrajectory", "compile_controller"):
        assert name in mm.__all__ and name in mm.__doc__
    assert "CLASSES" in text and "FUNCTIONS" in text and "class DecouplingController" in text
    assert all(hasattr(mm, name) for name in mm.__all__)
    assert not [name for name in mm.__all__ if name.startswith("_")]
