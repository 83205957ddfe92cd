"""Actuator, speed and position limits from a robot's description: refused, widened, saturated, stopped."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi.regularity.preflight import preflight_transient

pytest.importorskip("yourdfpy")

THETA2_LIMIT = '<limit lower="-0.5" upper="0.5" effort="100" velocity="10"/>'
THETA3_LIMIT = '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>'


def paper_with_urdf_arm(*edits, policy=None):
    """The paper's scenario with its arm read from the paper's URDF (efforts 100, velocities 10
    on theta2 and theta3), edited; the controller's policy the robot's own unless given."""
    text = mm.rtr_urdf()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    paper = mm.paper_scenario(actuator_limits=None)  # the file's limits only (not the preset's)
    arm = mm.SerialArm.from_urdf(text, mount=(0.2, 0.0, 0.0))
    robot = mm.build_model("rtr_limits", paper.robot.platform, arm, 9.81)
    if callable(policy):
        policy = policy(robot)
    controller = mm.DecouplingController(robot, mm.mazur_outputs(robot), 100.0, 100.0, policy=policy)
    return robot, controller, paper


def run(robot, controller, paper, t_final=0.6, **options):
    return mm.simulate(robot, controller, paper.trajectory, t_final, paper.q0, paper.z0, dt=2e-3, **options)


@pytest.mark.slow
def test_a_torque_beyond_the_files_effort_is_refused_naming_the_actuator():
    # f_theta2 holds ~(m2 + m3) g = 14.7 N against gravity at the start: 5 N is not enough
    robot, controller, paper = paper_with_urdf_arm((THETA2_LIMIT, THETA2_LIMIT.replace('effort="100"', 'effort="5"')))
    assert controller.policy.torque_limits == (np.inf, np.inf, np.inf, 5.0, 100.0)
    assert controller.policy.on_torque_limit == "refuse"
    with pytest.raises(mm.TorqueLimitError, match=r"t = 0 s: \|f_theta2\| = 1\d\.\d+ N > 5 N") as caught:
        run(robot, controller, paper)
    assert caught.value.actuator == "f_theta2" and caught.value.limit == 5.0


@pytest.mark.slow
def test_widened_or_saturated_limits_run():
    edit = (THETA2_LIMIT, THETA2_LIMIT.replace('effort="100"', 'effort="5"'))
    robot, controller, paper = paper_with_urdf_arm(edit, policy=lambda r: mm.RegularityPolicy.for_robot(r, scale=10))
    assert controller.policy.torque_limits[3] == 50.0
    result = run(robot, controller, paper, 0.2)
    assert result.completed and np.abs(result.u[:, 3]).max() <= 50.0
    robot, controller, paper = paper_with_urdf_arm(
        edit, policy=lambda r: mm.RegularityPolicy.for_robot(r, on_torque_limit="saturate"))
    result = run(robot, controller, paper, 0.2)
    assert np.abs(result.u[:, 3]).max() == pytest.approx(5.0, abs=1e-12)  # clipped at the file's effort


@pytest.mark.slow
def test_a_speed_beyond_the_files_velocity_is_refused_up_front_and_stops_the_run_with_an_event():
    # theta3 follows the start's transient: about 0.53 rad/s at 2 ms; the edited file allows 0.3 rad/s
    robot, controller, paper = paper_with_urdf_arm((THETA3_LIMIT, THETA3_LIMIT.replace('velocity="10"', 'velocity="0.3"')))
    with pytest.raises(mm.JointLimitError, match=r"velocity limit at t = 0\.0\d+ s: \|dtheta3/dt\| = 0\.3\d* rad/s "
                       r"> 0\.3 rad/s") as caught:
        run(robot, controller, paper)  # the pre-flight: the desired trajectory's joints need it at 0.06 s
    assert caught.value.joint == "theta3" and caught.value.condition == "velocity_limit"
    report = preflight_transient(controller, paper.trajectory, 0.6, paper.q0, paper.z0)
    v = report.violation  # the closed-form transient needs it already at 1.1 ms
    assert v.condition == "velocity_limit" and 5e-4 < v.time < 2e-3 and abs(v.value) == pytest.approx(0.3, rel=0.05)
    with pytest.raises(mm.JointLimitError, match="theta3"):
        report.raise_if_singular()
    result = run(robot, controller, paper, preflight=False)
    event = result.event
    assert not result.completed and event.condition == "velocity_limit"
    assert "theta3" in event.message and "rad/s > 0.3 rad/s" in event.message
    assert 0 < event.time < 0.6 and abs(event.margin) > 0.3
    assert np.abs(result.z[:, 4]).max() <= 0.3  # the kept rows are within the limit


@pytest.mark.slow
def test_the_preflights_joint_rates_are_the_runs():
    """The pre-flight's q̇_r (finite differences of the joints solving the closed-form transient)
    equal the simulated joint rates (the dynamics integrated, exact model) on the run's samples."""
    robot, controller, paper = paper_with_urdf_arm()
    report = preflight_transient(controller, paper.trajectory, 0.6, paper.q0, paper.z0)
    result = run(robot, controller, paper)
    assert report.regular and result.completed
    for k in range(3):  # measured: 2.0e-4, 6.6e-4, 5.1e-4 of each joint's peak rate
        predicted = np.interp(result.t, report.t, report.joint_rates[:, k])
        assert np.abs(predicted - result.z[:, 2 + k]).max() < 3e-3 * np.abs(result.z[:, 2 + k]).max()


@pytest.mark.slow
def test_a_joint_beyond_its_position_limit_stops_the_run():
    # theta2 starts at l3 = 0.2 m and sinks towards 0.064 m in the paper's run; the edited file stops it at 0.15
    robot, controller, paper = paper_with_urdf_arm((THETA2_LIMIT, THETA2_LIMIT.replace('lower="-0.5"', 'lower="0.15"')))
    with pytest.raises(mm.JointLimitError, match=r"position limit at t = 1\.12\d* s: theta2 = 0\.149\d* m outside "
                       r"\[0\.15, 0\.5\] m") as caught:
        run(robot, controller, paper, 2.0)  # the pre-flight: reachable, but only below the limit
    assert caught.value.joint == "theta2" and caught.value.condition == "position_limit"
    result = run(robot, controller, paper, 2.0, preflight=False)
    assert result.event.condition == "position_limit" and "theta2" in result.event.message
    assert " m outside [0.15, 0.5] m" in result.event.message
    assert result.q[:, 6].min() >= 0.15


@pytest.mark.slow
def test_the_paper_preset_limits_are_above_its_own_peaks():
    """The paper's run under the preset's default limits (refused): the whole 10 s completes on
    its closed form, with every actuator's peak below its limit (the peaks stated in
    paper.PAPER_TORQUE_LIMITS' comment)."""
    paper = mm.paper_scenario()
    assert paper.controller.policy.torque_limits == mm.paper.PAPER_TORQUE_LIMITS
    assert paper.controller.policy.on_torque_limit == "refuse"
    result = paper.run()
    assert result.completed and np.abs(result.e - result.closed_form()).max() < 1e-9
    peaks = np.abs(result.u).max(axis=0)
    np.testing.assert_allclose(peaks, [217.6, 190.9, 54.55, 18.20, 0.530], rtol=2e-3)
    assert np.all(peaks < np.array(mm.paper.PAPER_TORQUE_LIMITS) / 1.3)


@pytest.mark.slow
def test_the_paper_presets_limits_stop_the_singular_rk4_runaway_naming_the_actuator():
    """Weak gains (K_p = 1, K_d = 0.1) drive θ3 into 0; without limits the RK4 run keeps rows with
    2.83e4 N on the 1 kg prismatic link before the arm stop. The preset's limits stop it at the
    first sample above 50 N, naming f_2, its value and the time; no kept row is beyond a limit."""
    unlimited = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0, actuator_limits=None).run(method="rk4", preflight=False)
    assert unlimited.event.condition == "arm" and np.abs(unlimited.u[:, 3]).max() > 1e4
    result = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0).run(method="rk4", preflight=False)
    event = result.event
    assert event.condition == "torque_limit" and event.time < unlimited.event.time
    assert event.message.startswith(f"rtr_unicycle: torque limit at t = {event.time:g} s: |f_2| = ")
    assert event.message.endswith(" N > 50 N") and abs(event.margin) > 50
    assert np.all(np.abs(result.u) <= np.array(mm.paper.PAPER_TORQUE_LIMITS))


def test_the_paper_scenario_file_carries_the_presets_limits():
    """``make run``'s file (mm_casadi/data/paper.toml) refuses the same limits as the Python preset."""
    from mm_casadi.scenario_file import load_scenario

    run = load_scenario()
    assert run.scenario.controller.policy.torque_limits == mm.paper.PAPER_TORQUE_LIMITS
    assert run.scenario.controller.policy.on_torque_limit == "refuse"


def test_policy_for_robot_reads_the_robots_limits():
    paper = mm.paper_robot()
    assert mm.RegularityPolicy.for_robot(paper).torque_limits == mm.paper.PAPER_TORQUE_LIMITS  # the preset's
    assert mm.RegularityPolicy.for_robot(paper, scale=2).torque_limits == tuple(2 * np.array(mm.paper.PAPER_TORQUE_LIMITS))
    assert mm.RegularityPolicy.for_robot(mm.paper_robot(actuator_limits=None)).torque_limits is None
    with pytest.raises(ValueError, match="actuator_limits must be 5 values > 0"):
        mm.paper_robot(actuator_limits=(1.0, 2.0))
    with pytest.raises(ValueError, match="scale must be a finite number > 0"):
        mm.RegularityPolicy.for_robot(paper, scale=0.0)
    with pytest.raises(ValueError, match="torque_limits must be > 0"):
        mm.RegularityPolicy(torque_limits=(1.0, float("nan")))


def test_joint_limit_errors_name_joint_value_limit_and_unit():
    error = mm.JointLimitError("velocity_limit", "theta3", -0.41, 0.3, "rad/s", 0.25, "rtr")
    assert str(error) == "rtr: velocity limit at t = 0.25 s: |dtheta3/dt| = 0.41 rad/s > 0.3 rad/s"
    error = mm.JointLimitError("position_limit", "theta2", 0.149, (0.15, 0.5), "m", 1.5)
    assert str(error) == "position limit at t = 1.5 s: theta2 = 0.149 m outside [0.15, 0.5] m"


@pytest.mark.slow
def test_the_compiled_loop_refuses_the_presets_limits_as_the_python_loop_does(tmp_path):
    """The paper preset carries refused limits: the compiled closed loops run it, and stop where the
    Python RK4 loop stops — the runaway above ends at the same sample, on the same actuator, with no
    kept row beyond a limit; the paper's own run under its limits is the unlimited one."""
    scenario = mm.paper_scenario(Kp=1.0, Kd=0.1, t_final=3.0)
    python = scenario.run(method="rk4", preflight=False)
    cc = mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=tmp_path)
    c = cc.simulate(scenario.q0, scenario.z0, t_final=3.0, dt=1e-3)
    assert c.event.condition == "torque_limit" and c.event.message == python.event.message
    assert c.t[-1] == python.t[-1] and np.all(np.abs(c.u) <= np.array(mm.paper.PAPER_TORQUE_LIMITS))
    np.testing.assert_allclose(c.q, python.q, rtol=0, atol=1e-9)
    paper = mm.paper_scenario()
    run = mm.compile_controller(paper.controller, paper.trajectory, build_dir=tmp_path).simulate(
        paper.q0, paper.z0, t_final=2.0, method="dop853", rtol=1e-12, atol=1e-12)
    assert run.event is None and np.max(np.abs(run.u) / np.array(mm.paper.PAPER_TORQUE_LIMITS)) < 1
    with pytest.raises(mm.errors.TorqueLimitError, match=r"\|tau_R\| = "):
        tight = mm.paper_scenario(actuator_limits=(1.0, 1.0, 1.0, 1.0, 1.0))
        mm.compile_controller(tight.controller, tight.trajectory, build_dir=tmp_path).simulate(
            tight.q0, tight.z0, t_final=0.1)
