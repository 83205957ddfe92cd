"""Figures: signals named by the output map, no axis offset under a title, legends off the
drawings, labelled colour bars, and the file formats."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import plots


@pytest.fixture(scope="module")
def run():
    scenario = mm.paper_scenario(t_final=1.0)
    return scenario, scenario.run()


def overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.slow
def test_error_figures_name_the_outputs_and_need_no_offset(run):
    scenario, result = run
    figures = plots.paper_figures(result, scenario.robot)  # gains from the result
    for i, name in enumerate(("X", "Y", "x_p", "y_p", "z_p")):
        ax = figures[f"fig{i + 2}"].axes[0]
        assert f"of {name}" in ax.get_title() and "output" not in ax.get_title()
        assert name in ax.get_ylabel()
    fig6 = figures["fig6"]  # z_p: errors of 1e-12 m, scaled into the label, not an offset text
    fig6.canvas.draw()
    ax = fig6.axes[0]
    assert ax.yaxis.get_offset_text().get_text() == ""
    assert "10^{-1" in ax.get_ylabel()
    ticks = [float(t.get_text().replace("−", "-")) for t in ax.get_yticklabels() if t.get_text()]
    assert max(abs(v) for v in ticks) >= 0.1  # the axis reads in the label's unit


@pytest.mark.parametrize("name", ["fig7", "fig8"])
def test_posture_legends_cover_no_drawing(run, name):
    scenario, result = run
    fig = plots.paper_figures(result, scenario.robot)[name]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (legend,) = fig.legends
    box = legend.get_window_extent(renderer)
    assert not any(ax.get_legend() for ax in fig.axes)
    for ax in fig.axes:
        assert not overlaps(box, ax.get_window_extent(renderer))
    labels = [t.get_text() for t in legend.get_texts()]
    assert "end-effector" in labels and any(label.startswith("arm") for label in labels)


def test_sweep_colour_bars_are_labelled():
    outputs = mm.mazur_outputs(mm.paper_robot())
    angles = np.linspace(-np.pi, np.pi, 9)
    joint = mm.sweep_joint_space(outputs, {"theta1": angles, "theta3": angles})
    plane = mm.sweep_platform_frame(outputs, np.linspace(-0.4, 0.8, 9), np.linspace(-0.6, 0.6, 9), 0.0)
    figures = plots.sweep_figures(joint, plane)
    labels = [ax.get_ylabel() for fig in figures.values() for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert labels == [plots.MARGIN_LABELS["det_Phi_m"], plots.MARGIN_LABELS["det_Phi_r"],
                      plots.MARGIN_LABELS["det_Phi_m"], plots.MARGIN_LABELS["det_Phi_r"],
                      plots.MARGIN_LABELS["det_Phi_r"]]
    assert "m²" in plots.MARGIN_LABELS["det_Phi_r"]


def test_save_figures_formats_and_validation(run, tmp_path):
    scenario, result = run
    figure = {"e": plots.error_figure(result, 0)}
    (path,) = plots.save_figures(figure, tmp_path, format="svg")
    assert path.name == "e.svg" and "<svg" in path.read_text()
    for bad in (dict(format="gif"), dict(dpi=0), dict(dpi=float("nan")), dict(dpi="high")):
        with pytest.raises(ValueError, match="format|dpi"):
            plots.save_figures({"e": plots.error_figure(result, 0)}, tmp_path, **bad)


@pytest.mark.slow
def test_figures_for_another_robot_use_its_own_axes_and_outputs():
    """Six outputs (the omni platform) keep all six error plots; a sweep over (q2, q3) of the
    elbow arm labels its axes by those joints."""
    import numpy as np

    import mm_casadi as mm
    from mm_casadi import regularity

    omni = mm.omni_scenario(t_final=0.2)
    figures = plots.paper_figures(omni.run(), omni.robot)
    assert [k for k in figures if k.startswith("error_")] == [f"error_y{i}" for i in range(1, 7)]
    assert {"fig7", "fig8"} <= set(figures)
    rrr = mm.rrr_unicycle_scenario().controller.outputs
    joint = regularity.sweep_joint_space(rrr, {"q2": np.linspace(-3, 3, 7), "q3": np.linspace(-3, 3, 5)})
    fig = plots.sweep_figures(joint)["sweep_joint"]
    assert (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()) == ("q2", "q3")


def test_fig7_title_names_the_axis_that_is_stretched(run):
    """Paths 20 m long along X and under a metre across in the 8 × 2.5 in panel: Y is drawn at
    the larger scale; the same paths with X and Y exchanged: X is."""
    import dataclasses

    scenario, result = run
    long = lambda a: a * np.r_[10.0, np.ones(a.shape[1] - 1)]  # noqa: E731 (X × 10: 20 m)
    swap = lambda a: a[:, [1, 0, *range(2, a.shape[1])]]  # noqa: E731
    along_x = dataclasses.replace(result, q=long(result.q), y=long(result.y), yd=long(result.yd))
    along_y = dataclasses.replace(result, q=swap(along_x.q), y=swap(along_x.y), yd=swap(along_x.yd))
    assert np.ptp(along_x.y[:, 0]) > 18 and np.ptp(along_x.y[:, 1]) < 1
    assert plots.posture_xy_figure(along_x, scenario.robot).axes[0].get_title().endswith("(Y stretched)")
    assert plots.posture_xy_figure(along_y, scenario.robot).axes[0].get_title().endswith("(X stretched)")


def test_gallery_postures_are_drawn_to_scale():
    """Equal aspect on every robot's top view (platform outlines as they are, not parallelograms),
    even for a run much longer than it is wide."""
    s = mm.paper_scenario(t_final=0.5)
    r = s.run(method="rk4", dt=1e-2)
    fig = plots.gallery_figures({"paper": (s, r), "again": (s, r)})["gallery_postures"]
    for ax in fig.axes:
        assert ax.get_aspect() == 1.0
