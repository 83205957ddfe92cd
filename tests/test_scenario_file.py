"""Scenario files: the examples, reproducibility, overrides, refusals, safe expressions, spline tables, animation."""
import json
import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.cli import main
from mm_casadi.extension import desired_derivatives
from mm_casadi.scenario_file import (ExpressionSyntaxError, key_line, load_document, load_scenario, parse_expression,
                                     parse_number, spline_trajectory)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def paper_document() -> dict:
    return tomllib.loads((EXAMPLES / "paper.toml").read_text())


def write(path: Path, document: dict) -> Path:
    import tomli_w

    path.write_text(tomli_w.dumps(document))
    return path


# --- the examples ---------------------------------------------------------------------------

@pytest.mark.slow
def test_paper_file_reproduces_the_default_run_exactly(tmp_path):
    """The file run, the default command and the Python preset (what `make run` ran before
    scenario files) give the same CSV to the last digit and the same summary numbers (over 2 s of
    the paper's 10: the same horizon everywhere is the file's and the preset's default)."""
    assert load_scenario(EXAMPLES / "paper.toml").scenario.t_final == mm.paper_scenario().t_final == 10.0
    preset = mm.paper_scenario(t_final=2.0)
    result = preset.run(method="cvodes", dt=1e-3)
    result.to_csv(tmp_path / "preset.csv")
    today = result.summary(preset.controller.Kp, preset.controller.Kd)
    assert main(["simulate", "--scenario", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "file"),
                 "--no-figures", "--t-final", "2"]) == 0
    assert main(["simulate", "--out", str(tmp_path / "default"), "--no-figures", "--t-final", "2"]) == 0
    for run in ("file", "default"):
        assert (tmp_path / run / "trajectory.csv").read_bytes() == (tmp_path / "preset.csv").read_bytes()
        summary = json.loads((tmp_path / run / "summary.json").read_text())
        assert {k: summary[k] for k in today} == json.loads(json.dumps(today))
        assert summary["parameters"] == mm.RobotParameters().as_dict() and summary["Kp"] == [100.0] * 5


GALLERY = {"rrr_unicycle": mm.rrr_unicycle_scenario, "urdf_offset": mm.urdf_offset_scenario,
           "omni": mm.omni_scenario}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.toml")))
def test_each_example_runs_and_obeys_its_closed_form(name):
    run = load_scenario(EXAMPLES / f"{name}.toml", {"run.t_final": 3.0})
    result = run.simulate()
    assert result.completed and result.t[-1] == pytest.approx(3.0)
    # exact model: every error obeys the law's closed-form dynamics (2nd or 3rd order); a hybrid
    # law's (start from rest) from its switch on, the start-up mode having none
    closed_form = run.closed_form(result)
    defined = ~np.isnan(closed_form).any(axis=1)
    if result.modes:
        assert result.switches and np.array_equal(defined, result.t >= result.switches[-1].time)
    else:
        assert defined.all()
    assert np.abs(result.e - closed_form)[defined].max() < 1e-9
    assert np.abs(result.e[0]).max() > 1e-3  # a real transient, not a start on the reference
    if not hasattr(run.scenario.controller, "Kp"):  # the extended law: error plots against its 3rd-order form
        figures = run.figures(result)
        ny = result.e.shape[1]
        errors = [f"fig{i + 2}" for i in range(ny)] if ny == 5 else [f"error_y{i + 1}" for i in range(ny)]
        assert set(figures) == {*errors, "fig7", "fig8"}
        for key in errors:
            ax = figures[key].axes[0]
            assert float(ax.get_title().rsplit("= ", 1)[1].split()[0]) < 1e-9  # max |sim − closed form| [m]
            assert ("closed form| from t = " in ax.get_title()) == bool(result.modes)  # since the switch
            assert "error dynamics" in ax.get_legend().get_texts()[1].get_text()


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(GALLERY))
def test_gallery_examples_are_the_gallery_robots_and_tasks(name):
    s, g = load_scenario(EXAMPLES / f"{name}.toml").scenario, GALLERY[name]()
    assert s.robot.name == g.robot.name and s.t_final == g.t_final
    np.testing.assert_array_equal(s.q0, g.q0)
    np.testing.assert_array_equal(s.z0, g.z0)
    np.testing.assert_array_equal(s.controller.Kp, g.controller.Kp)
    np.testing.assert_array_equal(s.controller.Kd, g.controller.Kd)
    assert s.controller.outputs.labels == g.controller.outputs.labels
    times = np.linspace(0, g.t_final, 9)
    for a, b in zip(s.trajectory(times), g.trajectory(times)):
        np.testing.assert_array_equal(a, b)
    for q, z, _ in mm.random_states(g.robot.arm, g.robot.n_platform, g.robot.nz, 3, seed=4):
        for f in ("M", "Q_star", "D"):
            np.testing.assert_array_equal(np.asarray(getattr(s.robot.dynamics, f)(q)),
                                          np.asarray(getattr(g.robot.dynamics, f)(q)))


def test_output_specifications_from_the_file_match_the_python_ones():
    doc = paper_document()
    doc["outputs"] = {"name": "by_hand", "y1": [{"type": "world_point", "frame": "platform", "offset": [0.5, 0, 0]}],
                      "y2": [{"type": "expression", "expr": ["theta1", "theta2 + 0*x", "sin(theta3)"],
                              "labels": ["a", "b", "c"]}]}
    doc["initial"]["q"][-1] = -1.0
    outputs = load_document(doc).scenario.controller.outputs
    robot = outputs.robot
    by_python = mm.output_map(robot, y1=mm.WorldPoint("platform", (0.5, 0, 0)), y2=mm.JointCoordinates())
    doc["outputs"] = {"preset": "yamamoto_yun", "q_r_ref": ["pi/2", 0.2, "-pi/2"]}
    yy = load_document(doc).scenario.controller.outputs
    reference = mm.yamamoto_yun_outputs(robot, [np.pi / 2, 0.2, -np.pi / 2])
    for q, _, _ in mm.random_states(robot.arm, robot.n_platform, robot.nz, 4, seed=2):
        y, y_ref = np.asarray(outputs.functions["y"](q)).ravel(), np.asarray(by_python.functions["y"](q)).ravel()
        np.testing.assert_allclose(y[:4], y_ref[:4], rtol=0, atol=1e-15)
        assert y[4] == pytest.approx(np.sin(q[-1]), abs=1e-15)
        np.testing.assert_array_equal(np.asarray(yy.functions["Phi"](q)), np.asarray(reference.functions["Phi"](q)))
    assert outputs.labels[2:] == ("a", "b", "c")


# --- reproducibility, overrides, model mismatch, JSON ----------------------------------------

@pytest.mark.slow
def test_a_resolved_scenario_reproduces_its_run_bit_for_bit(tmp_path):
    doc = paper_document()
    doc["run"] = {"t_final": 1.0, "method": "rk4", "noise_std": 1e-3, "seed": 7}
    doc["plant"] = {"arm": {"m2": 1.2}}
    doc["initial"] = {"pose": [0.0, 0.0, 0.0], "arm_seed": [1.5, 0.2, -1.5]}
    doc["trajectory"] = {"name": "table", "times": np.linspace(0, 1.2, 25).tolist(),
                         "values": [[2 * t, 0, 0.5, -0.3 * math.cos(2 * t), 0.05] for t in np.linspace(0, 1.2, 25)]}
    first, again, other = tmp_path / "first", tmp_path / "again", tmp_path / "other"
    assert main(["simulate", "--scenario", str(write(tmp_path / "s.toml", doc)), "--out", str(first), "--no-figures"]) == 0
    resolved = tomllib.loads((first / "scenario.toml").read_text())
    assert resolved["run"]["seed"] == 7 and resolved["run"]["rtol"] == 1e-12 and resolved["policy"]["platform"] == 0.02
    assert len(resolved["initial"]["q"]) == 8 and resolved["plant"]["arm"]["m2"] == 1.2
    assert main(["simulate", "--scenario", str(first / "scenario.toml"), "--out", str(again), "--no-figures"]) == 0
    assert (again / "trajectory.csv").read_bytes() == (first / "trajectory.csv").read_bytes()
    assert (again / "scenario.toml").read_text() == (first / "scenario.toml").read_text()
    resolved["run"]["seed"] = 8  # the seed is what makes the noise: another one, another run
    assert main(["simulate", "--scenario", str(write(tmp_path / "o.toml", resolved)), "--out", str(other),
                 "--no-figures"]) == 0
    assert (other / "trajectory.csv").read_bytes() != (first / "trajectory.csv").read_bytes()


@pytest.mark.slow
def test_plant_overrides_make_the_plant_and_leave_the_model():
    doc = paper_document()
    doc["run"] = {"t_final": 1.0, "method": "rk4"}
    doc["plant"] = {"arm": {"m2": 1.2, "m3": 0.6}, "platform": {"r": 0.09}}
    run = load_document(doc)
    heavier = mm.paper_robot(m2=1.2, m3=0.6, r=0.09)
    q = np.random.default_rng(0).normal(size=8)
    np.testing.assert_array_equal(np.asarray(run.plant.dynamics.M(q)), np.asarray(heavier.dynamics.M(q)))
    np.testing.assert_array_equal(np.asarray(run.scenario.robot.dynamics.M(q)),
                                  np.asarray(mm.paper_robot().dynamics.M(q)))
    s = run.scenario
    expected = mm.simulate(heavier, s.controller, s.trajectory, 1.0, s.q0, s.z0, method="rk4")
    np.testing.assert_array_equal(run.simulate().e, expected.e)


def test_run_method_choices_are_the_registered_backends(monkeypatch):
    """``run.method`` is any backend of the registry (a backend registered here is a choice and is
    the one that runs); an unknown one is refused naming the registered ones."""
    from mm_casadi import backends

    assert {"cvodes", "rk4", "dop853", "compiled_rk4"} <= set(backends.backend_names())
    seen = []

    class Probe:
        def simulate(self, run):
            seen.append((run.method, run.t_final))
            return "probe"

    monkeypatch.setitem(backends._BACKENDS, "probe", Probe())
    doc = paper_document()
    doc["run"] = {"t_final": 0.5, "method": "probe", "preflight": False}
    assert load_document(doc).simulate() == "probe" and seen == [("probe", 0.5)]
    doc["run"]["method"] = "euler"
    with pytest.raises(mm.ScenarioFileError, match=r"run.method: .*must be one of.*'dop853'.*'probe'"):
        load_document(doc)


@pytest.mark.slow
def test_torque_limits_come_from_the_policy_table():
    doc = paper_document()
    doc["run"] = {"t_final": 0.5, "method": "rk4"}
    limits = [60.0, 60.0, 20.0, 20.0, 3.0]
    doc["policy"] = {"torque_limits": limits, "on_torque_limit": "saturate"}
    result = load_document(doc).simulate()
    assert result.completed and np.all(np.abs(result.u) <= np.array(limits) + 1e-12)
    assert np.any(np.isclose(np.abs(result.u), limits, rtol=0, atol=1e-12))  # the clip is active
    doc["policy"]["on_torque_limit"] = "refuse"
    with pytest.raises(mm.TorqueLimitError, match="at t = 0 s"):  # the paper's start needs 218 N m
        load_document(doc).simulate()
    doc["policy"]["torque_limits"] = limits[:3]
    with pytest.raises(mm.ScenarioFileError, match=r"policy.torque_limits: needs 5 values"):
        load_document(doc)


@pytest.mark.slow
def test_sampled_data_control_from_the_run_table():
    doc = paper_document()
    doc["run"] = {"t_final": 0.5, "method": "rk4", "control_period": 0.005, "delay": 1}
    run = load_document(doc)
    s = run.scenario
    expected = mm.simulate(s.robot, s.controller, s.trajectory, 0.5, s.q0, s.z0, method="rk4",
                           control_period=0.005, delay=1)
    result = run.simulate()
    np.testing.assert_array_equal(result.u, expected.u)
    assert np.abs(result.e - run.closed_form(result)).max() > 1e-6  # held inputs: not the continuous law
    doc["run"] = {"t_final": 0.5, "delay": 1}
    with pytest.raises(mm.ScenarioFileError, match="run.delay: needs run.control_period"):
        load_document(doc)


@pytest.mark.slow
def test_command_line_options_override_the_file(tmp_path):
    assert main(["simulate", "--scenario", str(EXAMPLES / "rrr_unicycle.toml"), "--out", str(tmp_path),
                 "--kp", "16", "--kd", "8", "--t-final", "1", "--method", "rk4", "--no-figures"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    resolved = tomllib.loads((tmp_path / "scenario.toml").read_text())
    assert summary["Kp"] == [16.0] * 5 and summary["method"] == "rk4" and summary["t_final"] == pytest.approx(1.0)
    assert resolved["controller"]["Kp"] == 16.0 and resolved["run"]["t_final"] == 1.0
    data = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    e0 = np.array([data[f"e{i}"][0] for i in range(1, 6)])
    assert data.size == 1001 and summary["max_deviation_from_closed_form"] < 1e-8 and np.abs(e0).max() > 1e-3


@pytest.mark.slow
def test_json_files_are_read_like_toml(tmp_path):
    (tmp_path / "paper.json").write_text(json.dumps(paper_document()))
    for name in ("paper.json", str(EXAMPLES / "paper.toml")):
        out = tmp_path / Path(name).stem / Path(name).suffix[1:]
        assert main(["simulate", "--scenario", str(tmp_path / name), "--out", str(out), "--t-final", "0.5",
                     "--no-figures"]) == 0
    assert (tmp_path / "paper" / "json" / "trajectory.csv").read_bytes() == \
        (tmp_path / "paper" / "toml" / "trajectory.csv").read_bytes()


@pytest.mark.slow
def test_codegen_and_sweep_take_a_scenario(tmp_path, capsys):
    assert main(["codegen", "--scenario", str(EXAMPLES / "rrr_unicycle.toml"), "--out", str(tmp_path / "c")]) == 0
    assert "rrr_unicycle_law" in (tmp_path / "c" / "rrr_unicycle.c").read_text()
    # the car-like example's extended law (a state of its own) is generated too: x = (q, z, ξ)
    assert main(["codegen", "--scenario", str(EXAMPLES / "car_like.toml"), "--out", str(tmp_path / "car")]) == 0
    assert "int rtr_car_control_state(" in (tmp_path / "car" / "rtr_car_api.h").read_text()
    assert main(["sweep", "--scenario", str(EXAMPLES / "rrr_unicycle.toml"), "--out", str(tmp_path / "s"),
                 "--resolution", "21"]) == 0
    with np.load(tmp_path / "s" / "sweep.npz") as data:
        assert data["q1"].shape == (21,) and data["q3"].shape == (21,) and "platform_x_p" in data.files
        # the elbow arm's lever-arm margin vanishes with the elbow straight (q3 = 0)
        straight = np.argmin(np.abs(data["q3"]))
        assert data["q3"][straight] == 0 and np.abs(data["margin_arm"][:, straight]).max() < 1e-6
        assert np.abs(data["margin_arm"]).max() > 0.05
    assert {"sweep_joint.png", "sweep_platform.png"} <= {p.name for p in (tmp_path / "s").iterdir()}  # any robot's heat maps


# --- refusals: exit status 2 naming the key, never a traceback --------------------------------

def _edit(doc, path, value):
    *tables, last = path
    node = doc
    for name in tables:
        node = node.setdefault(name, {}) if isinstance(name, str) else node[name]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return doc


BAD = [
    (("run", "t_fnal"), 3.0, "run.t_fnal", "unknown key"),
    (("arm", "mount"), [0.2, 0, 0], "arm.mount", "unknown key"),
    (("controller", "Kp"), True, "controller.Kp", "must be a number"),
    (("controller", "Kd"), [100, 100], "controller.Kd", "needs 1 or 5"),
    (("platform", "type"), "hovercraft", "platform.type", "must be one of"),
    (("platform", "b"), -0.2, "platform", "UnicyclePlatform.b"),
    (("run", "dt"), 0, "run.dt", "> 0"),
    (("initial", "q"), [0, 0, 0, 0, 0, "pi/2", 0.2, 0.0], "initial.q", "arm"),  # theta3 = 0: arm singular
    (("initial", "q"), [0, 0, 0, 0, 0, "acos(-2/3)", 0.2, "-pi/2"], "initial.q", "platform"),  # tool on the axle
    (("initial", "q"), [0, 0, 0], "initial.q", "needs 8"),
    (("trajectory", "y", 3), "-0.3*cos(2*s)", "trajectory.y[3]", "undefined name 's'"),
    (("trajectory", "y", 1), "__import__('os').system('echo hi')", "trajectory.y[1]", "not allowed"),
    (("trajectory", "y", 1), "t.real", "trajectory.y[1]", "not allowed"),
    (("trajectory", "y", 1), "(lambda: 1)()", "trajectory.y[1]", "not allowed"),
    (("trajectory", "y", 1), "[t][0]", "trajectory.y[1]", "not allowed"),
    (("trajectory", "y", 2), "0.5 + t*", "trajectory.y[2]", "cannot parse"),
    (("trajectory", "y", 4), None, "trajectory.y", "needs 5 entries"),
    (("trajectory", "y", 2), "5.0", "trajectory", "out of the arm's reach"),  # x_p = 5 m at t = 0
    (("trajectory", "y", 2), "0.5 + 0.2*t", "trajectory", "out of the arm's reach"),  # leaves later
    (("outputs", "preset"), "mazur2", "outputs.preset", "must be one of"),
    (("arm", "a"), "sqrt(", "arm.a", "cannot parse"),
]


@pytest.mark.slow
@pytest.mark.parametrize("path, value, key, words", BAD, ids=[b[2] + ":" + b[3] for b in BAD])
def test_bad_files_exit_2_naming_the_key(tmp_path, capsys, path, value, key, words):
    file = write(tmp_path / "bad.toml", _edit(paper_document(), path, value))
    assert main(["simulate", "--scenario", str(file), "--out", str(tmp_path / "out"), "--t-final", "2",
                 "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert f"{key}:" in err and words in err and "Traceback" not in err
    assert not (tmp_path / "out" / "trajectory.csv").exists()


@pytest.mark.parametrize("tables, wrong, meant", [
    ((), "controler", "controller"),
    (("controller",), "kp", "Kp"),
    (("run",), "t_fnal", "t_final"),
    (("platform",), "B", "b"),
], ids=["table", "key", "key_with_default", "case"])
def test_a_misspelled_table_or_key_is_named_with_its_near_match(tmp_path, capsys, tables, wrong, meant):
    """``[controler]`` is not reported as a missing ``controller`` alone, nor ``kp`` as a missing
    ``Kp``: the message names the key the file has and the one it was likely meant as."""
    doc = paper_document()
    node = doc
    for name in tables:
        node = node[name]
    node[wrong] = node.pop(meant)
    file = write(tmp_path / "typo.toml", doc)
    assert main(["simulate", "--scenario", str(file), "--out", str(tmp_path / "out"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert wrong in err and repr(meant) in err and "Traceback" not in err, err


def test_bad_start_out_of_reach_names_the_seed(tmp_path, capsys):
    doc = paper_document()
    doc["initial"] = {"pose": [0, 0, 0], "arm_seed": [0.1, 0.0, -0.5]}
    doc["trajectory"]["y"][2] = "1.5"
    assert main(["simulate", "--scenario", str(write(tmp_path / "b.toml", doc)), "--out", str(tmp_path)]) == 2
    assert "initial.arm_seed:" in capsys.readouterr().err


def test_errors_give_the_file_line(tmp_path, capsys):
    text = (EXAMPLES / "rrr_unicycle.toml").read_text().replace('name = "q2"', 'name = "q2"\nmas = 1.0')
    (tmp_path / "typo.toml").write_text(text)
    line = text.splitlines().index("mas = 1.0") + 1
    assert main(["simulate", "--scenario", str(tmp_path / "typo.toml"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"typo.toml:{line}: arm.joints[1].mas: unknown key" in err
    (tmp_path / "syntax.toml").write_text("[run]\nt_final = 1.0\nmethod = rk4\n")
    assert main(["simulate", "--scenario", str(tmp_path / "syntax.toml"), "--out", str(tmp_path)]) == 2
    assert "syntax.toml:3:" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text('{"run": {"t_final": 1.0,}}')
    assert main(["simulate", "--scenario", str(tmp_path / "bad.json"), "--out", str(tmp_path)]) == 2
    assert "bad.json:1:" in capsys.readouterr().err
    assert main(["simulate", "--out", str(tmp_path), "--dt", "0"]) == 2
    assert "argument --dt: the value must be a finite number > 0, got '0'" in capsys.readouterr().err


def test_key_line_finds_nested_keys_and_arrays_of_tables():
    text = "[run]\nt_final = 1\n\n[[arm.joints]]\nmass = 1\n[[arm.joints]]\nmass = 2\n[arm]\nmount = [0, 0, 1]\n"
    assert key_line(text, "run.t_final") == 2
    assert key_line(text, "arm.joints[1].mass") == 7
    assert key_line(text, "arm.joints[0].com") == 4  # missing key: its table
    assert key_line(text, "arm.mount[2]") == 9
    assert key_line(text, "policy.arm") is None


# --- expressions ----------------------------------------------------------------------------

def test_expressions_evaluate_like_numpy():
    t = ca.SX.sym("t")
    f = ca.Function("f", [t], [ca.vertcat(*[parse_expression(e, {"t": t}) for e in (
        "-0.3*cos(2*t) + 2**-t", "atan2(sin(t), -1.5) / sqrt(1 + t**2)", "exp(-t)*tanh(3*t) - log(2 + t)",
        "-t**2", "pi*e", "fmax(abs(t - 1), tan(t/4))")])])
    for v in (0.0, 0.7, 2.3):
        expected = [-0.3 * np.cos(2 * v) + 2 ** -v, np.arctan2(np.sin(v), -1.5) / np.sqrt(1 + v ** 2),
                    np.exp(-v) * np.tanh(3 * v) - np.log(2 + v), -v ** 2, np.pi * np.e,
                    max(abs(v - 1), np.tan(v / 4))]
        np.testing.assert_allclose(np.asarray(f(v)).ravel(), expected, rtol=1e-15, atol=1e-15)
    assert parse_number("pi/2") == np.pi / 2 and parse_number(3) == 3.0


@pytest.mark.parametrize("text", ["__import__('os')", "t.real", "x + 1", "sin(t, 2)", "sin(x=t)", "lambda: t",
                                  "[t][0]", "t if t else 1", "t < 1", "'t'", "open('f')", "t; t", "globals()",
                                  "ca.sin(t)", "{t}", "2j"])
def test_expressions_outside_the_allow_list_are_refused_quoting_them(text):
    with pytest.raises(ExpressionSyntaxError) as info:
        parse_expression(text, {"t": ca.SX.sym("t")})
    assert repr(text) in str(info.value) or repr(text.strip()) in str(info.value)


def test_numbers_must_be_constant_and_finite():
    for bad in ("t", "1/0 + inf", "log(0)", True, [1]):
        with pytest.raises(ExpressionSyntaxError):
            parse_number(bad)


# --- spline tables --------------------------------------------------------------------------

def test_quintic_spline_is_c4_and_its_derivatives_follow_the_sampled_curve():
    times = np.linspace(0, 4, 81)
    trajectory = spline_trajectory(times, np.c_[np.sin(times), np.cos(2 * times)])
    D = desired_derivatives(trajectory)
    t = np.linspace(0.3, 3.7, 40)
    values = [np.asarray(v).T for v in D.map(t.size)(t[None, :])]
    truth = [np.c_[np.sin(t), np.cos(2 * t)], np.c_[np.cos(t), -2 * np.sin(2 * t)],
             np.c_[-np.sin(t), -4 * np.cos(2 * t)], np.c_[-np.cos(t), 8 * np.sin(2 * t)]]
    for k, tol in enumerate((1e-9, 1e-7, 1e-5, 1e-3)):  # h = 0.05: O(h^(6-k))
        assert np.abs(values[k] - truth[k]).max() < tol
    s = ca.SX.sym("s")
    jerk = ca.Function("j", [s], [ca.jacobian(D(s)[3], s), D(s)[3]])
    for knot in times[5:-5:7]:  # jerk and its derivative continuous across the knots
        below, above = (np.asarray(v).ravel() for v in jerk(knot - 1e-10)), (np.asarray(v).ravel() for v in jerk(knot + 1e-10))
        for a, b in zip(below, above):
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="increasing"):
        spline_trajectory([0, 2, 1, 3, 4, 5], np.zeros(6))


@pytest.mark.slow
def test_a_table_trajectory_is_tracked_with_the_closed_form_error():
    doc = paper_document()
    times = np.linspace(0, 2.5, 51)
    doc["trajectory"] = {"name": "table", "times": times.tolist(),
                         "values": np.c_[2 * times, 0.2 * np.sin(times), 0.5 + 0 * times, -0.3 * np.cos(2 * times),
                                         0.05 * np.sin(3 * times)].tolist()}
    doc["run"] = {"t_final": 2.0}
    run = load_document(doc)
    result = run.simulate()
    assert result.completed and np.abs(result.e - run.closed_form(result)).max() < 1e-9
    np.testing.assert_allclose(result.yd[::500, 3], -0.3 * np.cos(2 * result.t[::500]), atol=1e-8)
    doc["run"] = {"t_final": 3.0}
    with pytest.raises(mm.ScenarioFileError, match="run.t_final"):
        load_document(doc)


def test_a_nan_in_a_table_trajectory_names_its_row_and_column(tmp_path):
    doc = paper_document()
    times = np.linspace(0, 2.5, 11)
    values = np.c_[2 * times, 0 * times, 0.5 + 0 * times, -0.3 * np.cos(2 * times), 0 * times]
    values[4, 3] = np.nan
    doc["trajectory"] = {"name": "table", "times": times.tolist(), "values": values.tolist()}
    with pytest.raises(mm.ScenarioFileError, match=r"trajectory.values\[4\]\[3\]: .*finite"):
        load_document(doc)
    lines = ["t,X,Y,x_p,y_p,z_p"] + [",".join(map(repr, r)) for r in np.c_[times, values].tolist()]
    (tmp_path / "table.csv").write_text("# desired outputs\n" + "\n".join(lines) + "\n")
    doc["trajectory"] = {"name": "table", "file": str(tmp_path / "table.csv")}
    with pytest.raises(mm.ScenarioFileError, match=r"table.csv:7: row 5, column 5 \(y_p\) is nan"):
        load_document(doc)


@pytest.mark.parametrize("expression, value, time", [("sqrt(1 - t)", "nan", "1.01"), ("1/(t - 1)", "inf", "1")])
def test_a_non_finite_trajectory_expression_names_the_output_and_the_time(expression, value, time):
    doc = paper_document()
    doc["trajectory"]["y"][4] = expression
    with pytest.raises(mm.NonFiniteResultError, match=rf"output 4 \(z_p\) is {value} at t = {time} s") as info:
        load_document(doc).simulate()
    assert "gains" not in str(info.value)


# --- animation ------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("fps, t_final, frames", [(10, 0.5, 6), (4, 0.6, 3)])
def test_animate_writes_one_frame_per_period(tmp_path, fps, t_final, frames, capsys):
    from PIL import Image

    assert main(["simulate", "--scenario", str(EXAMPLES / "omni.toml"), "--out", str(tmp_path), "--t-final",
                 str(t_final), "--no-figures", "--animate", "--fps", str(fps)]) == 0
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == frames and gif.info["duration"] == pytest.approx(1000 / fps, abs=1)
        gif.seek(frames - 1)
        assert np.asarray(gif.convert("RGB")).std() > 10  # drawn, not blank
    assert f"{frames} frames" in capsys.readouterr().out


def test_frame_indices_and_animation_refusals(tmp_path):
    from mm_casadi.animation import animate, frame_indices

    t = np.arange(0, 1.0005, 0.001)
    np.testing.assert_array_equal(frame_indices(t, 5), [0, 200, 400, 600, 800, 1000])
    with pytest.raises(ValueError, match="fps"):
        frame_indices(t, 0)
    assert main(["simulate", "--out", str(tmp_path), "--animate", "--fps", "0"]) == 2
    s = mm.paper_scenario(t_final=0.1)
    result = s.run()
    with pytest.raises(ValueError, match="gif or .mp4"):
        animate(result, s.robot, tmp_path / "a.avi")
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        with pytest.raises(ValueError, match="ffmpeg"):
            animate(result, s.robot, tmp_path / "a.mp4")
    else:
        assert animate(result, s.robot, tmp_path / "a.mp4", fps=20) == 3 and (tmp_path / "a.mp4").stat().st_size > 0


def test_summary_names_the_units_of_its_entries():
    """By hand from the paper's closed forms: ``det Φ_m = −(2/b)[(l2 + l3 cos θ3) cos θ1 + a]``
    is a pure number, ``det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3)`` is in m²."""
    run = load_scenario(EXAMPLES / "paper.toml", {"run.t_final": 0.2})
    units = run.summary(run.simulate())["units"]
    assert units["min_abs_det_Phi_m"] == "1" and units["min_abs_det_Phi_r"] == "m^2"
    assert units["max_abs_u"] == ["N m", "N m", "N m", "N", "N m"] and units["final_abs_error"] == ["m"] * 5
