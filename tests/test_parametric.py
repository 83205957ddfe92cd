"""Parametric models for every robot: parts declare their masses, the model is cast to symbols,
a payload or a link mass at run time equals rebuilding the robot with it."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import gallery
from mm_casadi.cli import main
from mm_casadi.runtime import model_parameters, runtime_functions, with_payload

REPO = Path(__file__).resolve().parent.parent


def _law_at(scenario, rng):
    """``f, p -> u`` of a law Function at one random state near the start."""
    q = scenario.q0 + 0.01 * rng.normal(size=scenario.robot.nq)
    z = rng.normal(size=scenario.robot.nz)
    desired = [np.asarray(a).ravel() for a in scenario.trajectory(0.3)]
    return lambda f, p: np.asarray(f(q, z, *desired, p)[0]).ravel()


def _rebuilt(controller, robot):
    return dataclasses.replace(controller, robot=robot, outputs=controller.outputs.rebuild(robot))


@pytest.mark.slow
@pytest.mark.parametrize("make", [gallery.omni_scenario, gallery.urdf_offset_scenario, gallery.rrr_unicycle_scenario],
                         ids=["omni", "urdf_offset", "elbow"])
def test_a_payload_and_a_link_mass_at_run_time_equal_rebuilding_the_robot(make, rng):
    # the omni and offset-axle platforms, the paper's RTR, a URDF arm and DH rows: each declares
    # its masses; the parametric law at (payload, link mass) equals the fixed law of the robot
    # rebuilt with them, from numbers (to 1e-12)
    scenario = make()
    P, law, _ = runtime_functions(scenario.controller, parametric=True)
    arm, platform = scenario.robot.arm, scenario.robot.platform
    declared = [p.name for p in arm.parameters()] + [p.name for p in platform.parameters()]
    assert P.names[:P.n_model] == ("payload_mass", "payload_x", "payload_y", "payload_z", *declared)
    assert len(arm.parameters()) == len(arm.joint_names) and len(platform.parameters()) >= 1
    mass, position = 0.7, (0.05, -0.02, 0.03)
    link, heavier = arm.parameters()[1].name, 1.5 * arm.parameters()[1].value
    chassis = platform.parameters()[0]
    robot = mm.build_model(scenario.robot.name, platform.with_parameters(**{chassis.name: 2 * chassis.value}),
                           arm.with_parameters(**{link: heavier}), scenario.robot.gravity)
    robot = with_payload(robot, mass, position)
    fixed = runtime_functions(_rebuilt(scenario.controller, robot))
    at = _law_at(scenario, rng)
    p = P.vector(payload_mass=mass, payload_position=position, **{link: heavier, chassis.name: 2 * chassis.value})
    want = at(fixed[1], fixed[0].defaults)
    assert np.abs(at(law, p) - want).max() <= 1e-12 * np.abs(want).max()
    assert np.abs(at(law, P.defaults) - want).max() > 1e-3 * np.abs(want).max()  # the parameters matter


def test_parts_declare_their_masses_and_refuse_unknown_names():
    robot = mm.paper_robot()
    assert [p.name for p in robot.arm.parameters()] == ["m1", "m2", "m3"]
    assert [(p.name, p.value, p.unit) for p in robot.platform.parameters()] == [("m_p", 20.0, "kg"), ("m_w", 1.0, "kg")]
    assert robot.arm.with_parameters(m2=1.5).m2 == 1.5 and robot.arm.m2 == 1.0
    with pytest.raises(ValueError, match="no parameter.*I2.*declared: m1, m2, m3"):
        robot.arm.with_parameters(I2=1.0)
    serial = mm.SerialArm.from_dh(gallery.rrr_dh_rows())
    assert [p.name for p in serial.parameters()] == ["mass_link1", "mass_link2", "mass_link3"]
    assert [p.value for p in serial.with_parameters(mass_link2=2.5).parameters()] == [1.5, 2.5, 0.6]
    with pytest.raises(mm.ModelError, match="mass_link2 must be finite and > 0"):
        serial.with_parameters(mass_link2=-1.0)
    assert robot.gravity == 9.81
    with pytest.raises(ValueError, match="gravity must be a finite number >= 0"):
        mm.build_model("x", robot.platform, robot.arm, float("nan"))


def test_a_payload_robot_carries_its_payload_into_the_model_parameters():
    robot = with_payload(mm.paper_robot(), 0.4, (0.1, 0.0, 0.0))
    values = {p.name: p.value for p in model_parameters(robot)}
    assert values["payload_mass"] == 0.4 and values["payload_x"] == 0.1 and values["m2"] == 1.0


@pytest.mark.slow
def test_cli_parametric_codegen_of_a_scenario_file(tmp_path):
    # a robot from a scenario file has no paper record: its gravity is the model's
    assert main(["codegen", "--parametric", "--scenario", str(REPO / "examples" / "omni.toml"),
                 "--out", str(tmp_path)]) == 0
    interface = json.loads(next(tmp_path.glob("*_interface.json")).read_text())
    names = interface["parameters"]["names"]
    assert interface["variant"] == "parametric" and names[:4] == ["payload_mass", "payload_x", "payload_y", "payload_z"]
    assert {"m1", "m2", "m3", "m_p", "m_w"} <= set(names)


@pytest.mark.slow
def test_compiled_payload_at_run_time_equals_regenerating_with_it_for_a_urdf_arm(tmp_path, rng):
    scenario = gallery.urdf_offset_scenario()
    parametric = mm.compile_controller(scenario.controller, build_dir=tmp_path, parametric=True)
    mass, position = 0.6, (0.0, 0.02, 0.04)
    regenerated = mm.compile_controller(_rebuilt(scenario.controller, with_payload(scenario.robot, mass, position)),
                                        build_dir=tmp_path)
    at_run_time = parametric.with_parameters(payload_mass=mass, payload_position=position)
    q, z = scenario.q0 + 0.01 * rng.normal(size=scenario.robot.nq), rng.normal(size=scenario.robot.nz)
    desired = scenario.trajectory(0.4)
    want = regenerated.torque(q, z, *desired)
    assert np.abs(at_run_time.torque(q, z, *desired) - want).max() <= 1e-12 * np.abs(want).max()


@pytest.mark.slow
def test_a_library_without_a_trajectory_has_the_law_and_says_what_it_lacks(tmp_path):
    scenario = mm.paper_scenario()
    cc = mm.compile_controller(scenario.controller, build_dir=tmp_path)
    desired = scenario.trajectory(0.2)
    np.testing.assert_allclose(cc.torque(scenario.q0, scenario.z0, *desired),
                               scenario.controller.torque(scenario.q0, scenario.z0, *desired), rtol=1e-12)
    assert cc.interface["trajectory"] is None and "desired" not in cc.interface["functions"]
    with pytest.raises(mm.LibraryError, match="generated without one"):
        cc.simulate(scenario.q0, scenario.z0, t_final=0.1)
    assert "simulate" not in cc.library.functions
