"""The simulation engine: one argument check into a Run, the loop as data, integrators as
registered backends; a run too long for the memory refused before anything is allocated."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import backends
from mm_casadi.cli import main


@pytest.fixture(scope="module")
def scenario():
    return mm.paper_scenario(t_final=0.1, actuator_limits=None)  # the compiled backends: no refused limits


class _Recorder:
    """A backend that keeps the Run it gets (what the engine hands any integrator)."""

    def __init__(self):
        self.runs = []

    def simulate(self, run):
        self.runs.append(run)
        return "recorded"


@pytest.fixture
def recorder():
    backend = _Recorder()
    backends.register_backend("recorder", backend)
    yield backend
    backends._BACKENDS.pop("recorder")


def test_a_registered_backend_gets_the_checked_run(scenario, recorder):
    s = scenario
    assert "recorder" in backends.backend_names()
    out = mm.simulate(s.robot, s.controller, s.trajectory, 0.1, list(s.q0), s.z0, method="recorder", dt=1e-2,
                      noise_std=0.01, control_period=2e-2, delay=1)
    run = recorder.runs[-1]
    assert out == "recorded" and run.law is s.controller and run.method == "recorder"
    np.testing.assert_array_equal(run.x0, np.r_[s.q0, s.z0])  # (q0, z0, ξ0) as one checked vector
    assert run.loop == mm.Sampled(2e-2, 1) and (run.n_steps, run.h, run.decimation) == (10, 1e-2, 1)
    np.testing.assert_array_equal(run.noise_std, np.full(s.robot.nq + s.robot.nz, 0.01))
    # the noise is drawn once per sample, reproducibly, and zero on the law's own state
    np.testing.assert_array_equal(run.noise(3), run.noise(3))
    assert run.noise(3).shape == (3, s.robot.nq + s.robot.nz)


def test_continuous_is_the_default_loop_and_sampled_is_the_same_as_control_period(scenario, recorder):
    s = scenario
    mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="recorder")
    assert recorder.runs[-1].loop == mm.Continuous() and recorder.runs[-1].n_steps == 100
    mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="recorder",
                loop=mm.Sampled(5e-3, predictor="mid"))
    assert recorder.runs[-1].loop.alpha == 0.5 and recorder.runs[-1].n_steps == 100


@pytest.mark.parametrize("kwargs, message", [
    ({"method": "euler"}, "method must be one of 'cvodes', 'rk4'"),
    ({"loop": mm.Continuous(), "control_period": 1e-3}, "either loop or control_period"),
    ({"delay": 1}, "delay and predictor need a control_period"),
    ({"loop": "sampled"}, "loop must be Continuous"),
    ({"dt": 3e-2}, "multiple of dt"),
    ({"chunk": 0}, "chunk must be a positive integer"),
    ({"noise_std": -1.0}, "noise_std must be finite and >= 0"),
    ({"state0": [1.0]}, "state0"),
    ({"u_max": [1.0, 2.0]}, "u_max"),
])
def test_bad_arguments_are_refused_once_naming_them(scenario, kwargs, message):
    s = scenario
    with pytest.raises(ValueError, match=message):
        mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, **kwargs)


@pytest.mark.parametrize("kwargs", [{}, {"period": -1e-3}, {"period": 1e-3, "delay": -1},
                                    {"period": 1e-3, "predictor": "late"}])
def test_a_sampled_loop_checks_itself(kwargs):
    with pytest.raises((ValueError, TypeError)):
        mm.Sampled(**kwargs)


def test_a_run_too_long_for_the_memory_is_refused_before_allocating(scenario):
    s = scenario
    with pytest.raises(ValueError, match=r"1,000,000,000,000,001 samples, about .* GiB, more than"):
        mm.simulate(s.robot, s.controller, s.trajectory, 1e9, s.q0, s.z0, method="rk4", dt=1e-6)
    with pytest.raises(ValueError, match="samples, about"):  # the budget is an argument too
        mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, max_output_bytes=1000)


def test_the_cli_refuses_a_huge_rk4_request_with_exit_2_and_no_traceback(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "1e9", "--dt", "1e-6", "--method", "rk4"]) == 2
    err = capsys.readouterr().err
    assert "GiB" in err and "take a longer dt" in err and "Traceback" not in err


def test_the_compiled_backends_refuse_what_they_do_not_run(scenario):
    s = scenario
    with pytest.raises(ValueError, match="method='dop853' .*noise_std not supported"):
        mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="dop853", noise_std=0.1)
    other = mm.paper_robot(m_p=40.0)
    with pytest.raises(ValueError, match="compiled_rk4.*a plant other than the controller's model"):
        mm.simulate(other, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="compiled_rk4")


@pytest.mark.slow
def test_compiled_rk4_backend_equals_the_casadi_rk4_backend(scenario):
    s = scenario
    python = mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="rk4", dt=1e-3)
    compiled = mm.simulate(s.robot, s.controller, s.trajectory, 0.1, s.q0, s.z0, method="compiled_rk4", dt=1e-3)
    assert compiled.method == "compiled_rk4"
    np.testing.assert_allclose(compiled.q, python.q, atol=1e-11)
    np.testing.assert_allclose(compiled.u, python.u, rtol=1e-9, atol=1e-8)


@pytest.mark.slow
def test_output_dt_keeps_every_kth_sample_of_the_same_steps_and_fits_where_dt_would_not():
    """RK4 and CVODES with output_dt = 10 dt: the kept samples are the full run's every 10th
    (the same steps; CVODES to its tolerance), continuous and sampled loops; a budget the full
    output exceeds holds the decimated one; a run that stops keeps its last regular sample."""
    s = mm.paper_scenario(t_final=0.5)
    args = (s.robot, s.controller, s.trajectory, 0.5, s.q0, s.z0)
    for kw in ({"method": "rk4"}, {"method": "cvodes"}, {"method": "rk4", "control_period": 5e-3}):
        full = mm.simulate(*args, dt=1e-3, **kw)
        kept = mm.simulate(*args, dt=1e-3, output_dt=1e-2, **kw)
        assert kept.t.size == 51 and np.allclose(kept.t, full.t[::10], rtol=0, atol=1e-12)
        for key in ("q", "z", "u", "e"):
            np.testing.assert_allclose(getattr(kept, key), getattr(full, key)[::10], rtol=1e-9, atol=1e-9,
                                       err_msg=f"{kw} {key}")
    with pytest.raises(ValueError, match="samples, about .* more than .* take a longer dt or output_dt"):
        mm.simulate(*args, method="rk4", dt=1e-3, max_output_bytes=200_000)
    assert mm.simulate(*args, method="rk4", dt=1e-3, output_dt=1e-2, max_output_bytes=200_000).completed
    with pytest.raises(ValueError, match="output_dt .* whole multiple of dt"):
        mm.simulate(*args, method="rk4", dt=1e-3, output_dt=1.5e-3)
    robot = s.robot
    t = ca.SX.sym("t")
    towards_axle = mm.DesiredTrajectory(t, ca.vertcat(0.2 - 0.1 * t, 0.3, 0.2 - 0.1 * t, 0.3, 0.0))
    full = mm.simulate(robot, s.controller, towards_axle, 2.5, s.q0, np.zeros(5), method="rk4", preflight=False)
    kept = mm.simulate(robot, s.controller, towards_axle, 2.5, s.q0, np.zeros(5), method="rk4", preflight=False,
                       output_dt=0.1)
    assert kept.event.condition == full.event.condition == "platform" and kept.event.time == full.event.time
    assert kept.t[-1] == full.t[-1] and np.array_equal(kept.q[-1], full.q[-1])  # the last regular sample
    np.testing.assert_array_equal(kept.q[:-1], full.q[:-1:100][:kept.t.size - 1])


@pytest.mark.slow
def test_the_cli_takes_output_dt(tmp_path):
    """`--output-dt 0.01` with `--dt 0.001`: the CSV holds every 10th sample of the run."""
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "0.2", "--method", "rk4", "--output-dt", "0.01",
                 "--no-figures"]) == 0
    t = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1, usecols=0)
    np.testing.assert_allclose(t, np.arange(21) * 0.01, atol=1e-12)
