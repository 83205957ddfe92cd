"""One registry per kind: platform, arm, output-part and law types registered once, the scenario
schema and builder iterating them; thresholds keyed by condition name; presets written once."""
import sys
from pathlib import Path

import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import registry
from mm_casadi.scenario_file import load_document, load_scenario
from mm_casadi.scenario_file.types import TableType

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def paper_document() -> dict:
    return tomllib.loads(mm.PAPER_SCENARIO.read_text())


def test_each_kind_is_registered_once_with_its_types():
    assert registry.PLATFORMS.names() == ("unicycle", "omni", "car_like", "dual_steer", "steered_wheel")
    assert registry.PLATFORMS["omni"] is mm.OmniPlatform
    assert registry.ARMS.names() == ("rtr", "dh", "urdf")
    assert set(registry.OUTPUT_PARTS.names()) == {"world_point", "platform_point", "heading", "tool_angle",
                                                   "tool_orientation", "joint_coordinates", "expression"}
    assert registry.LAWS["static"] is mm.DecouplingController and registry.LAWS["extended"] is mm.ExtendedController
    assert registry.LAWS["integral"] is mm.IntegralController
    with pytest.raises(ValueError, match="unknown arm type 'scara' \\(registered: rtr, dh, urdf\\)"):
        registry.ARMS["scara"]
    with pytest.raises(ValueError, match="registered already"):
        registry.PLATFORMS.register("omni", mm.UnicyclePlatform)


def test_the_schema_offers_exactly_the_registered_types():
    doc = paper_document()
    doc["arm"] = {"type": "scara"}
    with pytest.raises(mm.ScenarioFileError, match="arm.type.*rtr.*dh.*urdf"):
        load_document(doc)


def test_a_new_output_part_is_one_registry_entry():
    """An output part registered from outside the package (the tool height in the world frame,
    as an expression part would give it) is read and built by the file's schema and builder."""
    tool_z = registry.OUTPUT_PARTS["platform_point"]
    registry.OUTPUT_PARTS.register("tool_height", TableType(
        lambda t, base_dir=None: t.string("frame", "tool"),
        lambda d, robot: mm.PlatformPoint(d["frame"], axes="z")))
    try:
        doc = paper_document()
        doc["outputs"] = {"name": "with_height", "y1": [{"type": "world_point"}],
                          "y2": [{"type": "platform_point", "axes": "xy"}, {"type": "tool_height"}]}
        outputs = load_document(doc).scenario.controller.outputs
        reference = load_document(paper_document()).scenario.controller.outputs
        q = np.array([0.3, -0.2, 0.4, 0, 0, 0.7, 0.1, -0.6])
        np.testing.assert_allclose(np.asarray(outputs.functions["y"](q)), np.asarray(reference.functions["y"](q)),
                                   atol=1e-15)
    finally:
        registry.OUTPUT_PARTS._types.pop("tool_height")
    assert tool_z is registry.OUTPUT_PARTS["platform_point"]


def test_thresholds_by_condition_name():
    s = mm.paper_scenario()
    by_name = mm.RegularityPolicy(by_condition={"platform": 0.05, "arm": 0.02})
    law = mm.DecouplingController(s.robot, s.controller.outputs, 100, 100, by_name)
    assert law.threshold("platform") == 0.05 and law.threshold("arm") == 0.02
    np.testing.assert_array_equal(law.thresholds, mm.RegularityPolicy(0.05, 0.02).thresholds(law.conditions))
    with pytest.raises(ValueError, match="two thresholds for 'platform'"):
        mm.RegularityPolicy(platform=0.1, by_condition={"platform": 0.05})
    with pytest.raises(ValueError, match="by_condition\\['speed'\\] must be a finite threshold > 0"):
        mm.RegularityPolicy(by_condition={"speed": -1.0})
    with pytest.raises(ValueError, match="threshold for 'speed', not a condition of .*conditions: platform, arm"):
        mm.DecouplingController(s.robot, s.controller.outputs, 100, 100, mm.RegularityPolicy(by_condition={"speed": 0.1}))


def test_the_start_is_refused_by_a_threshold_given_by_name():
    """The paper's start has the end-effector x_p = a + (l2 + l3 cos θ3) cos θ1 = a = 0.2 m ahead
    of the wheel axle (by hand: θ1 = π/2 points the arm sideways): 0.15 m passes, 0.25 m refuses."""
    s = mm.paper_scenario()
    margins = s.controller.outputs.margins(s.q0)
    assert margins["platform"] == pytest.approx(0.2, abs=1e-12)
    for threshold, refused in ((0.15, False), (0.25, True)):
        doc = paper_document()
        doc["policy"] = {"thresholds": {"platform": threshold}}
        if refused:
            with pytest.raises(mm.ScenarioFileError, match="initial.q.*platform"):
                load_document(doc)
        else:
            assert load_document(doc).scenario.controller.threshold("platform") == threshold
    doc = paper_document()
    doc["policy"] = {"thresholds": {"speed": 0.1}}
    with pytest.raises(mm.ScenarioFileError, match="policy.thresholds.speed.*not a condition"):
        load_document(doc)


@pytest.mark.parametrize("name", ["omni", "rrr_unicycle", "urdf_offset", "paper"])
def test_presets_are_written_once_as_packaged_files(name):
    """The gallery loads the packaged files; the examples are links to them, not copies."""
    packaged = mm.preset_file(name) if name != "paper" else mm.PAPER_SCENARIO
    example = EXAMPLES / f"{name}.toml"
    assert example.is_symlink() and example.resolve() == Path(str(packaged)).resolve()
    if name != "paper":
        s = getattr(mm, f"{name}_scenario")(Kp=7.0, t_final=2.0)
        assert s.t_final == 2.0 and np.all(s.controller.Kp == 7.0)
        f = load_scenario(example).scenario
        np.testing.assert_array_equal(getattr(mm, f"{name}_scenario")().q0, f.q0)


def test_paper_scenario_is_the_packaged_file_with_its_arguments_as_overrides(rng):
    """Section 5 written by hand here (y_d = (2t, 0, 0.5, −0.3 cos 2t, 0), K_p = K_d = 100, 10 s,
    q0 with θ2 = l3), the robot as paper_robot() builds it, overrides through the file's keys."""
    s = mm.paper_scenario()
    t = np.linspace(0, 3, 13)
    np.testing.assert_allclose(s.trajectory(t)[0], np.column_stack([2 * t, 0 * t, 0.5 + 0 * t, -0.3 * np.cos(2 * t),
                                                                     0 * t]), atol=1e-15)
    assert s.t_final == 10.0 and np.all(s.controller.Kp == 100.0) and np.all(s.controller.Kd == 100.0)
    np.testing.assert_array_equal(s.q0, [0, 0, 0, 0, 0, np.pi / 2, 0.2, -np.pi / 2])
    heavier = mm.paper_scenario(Kp=[1, 2, 3, 4, 5], Kd=9.0, t_final=2.0, l3=0.25, m3=0.7, g=9.5)
    assert heavier.q0[6] == 0.25 and heavier.t_final == 2.0 and np.all(heavier.controller.Kd == 9.0)
    np.testing.assert_array_equal(heavier.controller.Kp, [1, 2, 3, 4, 5])
    for scenario, robot in ((s, mm.paper_robot()), (heavier, mm.paper_robot(l3=0.25, m3=0.7, g=9.5))):
        q, z = rng.normal(size=8), rng.normal(size=5)
        for f in ("M", "D", "B"):
            np.testing.assert_array_equal(np.asarray(getattr(scenario.robot.dynamics, f)(q)),
                                          np.asarray(getattr(robot.dynamics, f)(q)), err_msg=f)
        u = rng.normal(size=5)  # gravity and the reduced model through the forward dynamics
        for a, b in zip(scenario.robot.dynamics.forward(q, z, u), robot.dynamics.forward(q, z, u)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)
        assert scenario.robot.params == robot.params
    with pytest.raises(TypeError, match="unknown robot parameter"):
        mm.paper_scenario(wheelbase=0.5)
    with pytest.raises(ValueError, match="l3"):
        mm.paper_scenario(l3=-0.1)

