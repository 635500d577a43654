"""The clinical outputs: the gait-cycle figure, titles that name the run, cable labels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from viz_fixtures import fabricate_result  # noqa: E402

from mbcdr_pin.plan.gait_data import GAIT_BAND_SD_DEG  # noqa: E402
from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.gait_figures import GAIT_CYCLE_NAME, cycle_phase, fig_gait_cycle  # noqa: E402


@pytest.fixture(scope="module")
def gait_result(leg):
    res = fabricate_result(leg, duration=3.2)
    res.meta = res.meta.with_values(
        task={"kind": "trajectory", "source": "/data/lab/walk.mot", "speed": 0.5,
              "span_s": 1.6, "cycles": 1, "periodic": True,
              "gait_roles": {"hip": "hip", "knee": "knee", "ankle": "ankle"}}, run="nominal")
    return res


def test_every_panel_legend_names_its_own_band_width(gait_result):
    fig = fig_gait_cycle(gait_result)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    # the widths written by hand (plan/gait_data.py): hip 5, knee 6, ankle 4 deg
    for ax, sd in zip(axes, ("5", "6", "4"), strict=True):
        legend = ax.get_legend()
        assert legend is not None, ax.get_title()
        texts = [t.get_text() for t in legend.get_texts()]
        assert f"normative ± {sd} deg" in texts, (ax.get_title(), texts)
    assert r"reference $\theta_d$" in [t.get_text() for t in axes[0].get_legend().get_texts()]


def test_cycle_phase_is_the_percentage_of_each_cycle():
    pct, idx = cycle_phase(np.array([0.0, 0.4, 1.6, 2.0, 3.19]), 1.6)
    np.testing.assert_allclose(pct, [0.0, 25.0, 0.0, 25.0, 99.375])
    assert idx.tolist() == [0, 0, 1, 1, 1]


def test_gait_cycle_figure_in_degrees_with_the_normative_band(gait_result):
    fig = fig_gait_cycle(gait_result)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in axes] == [
        "hip flexion (+) / extension (-)", "knee flexion (+) / extension (-)",
        "ankle dorsiflexion (+) / plantarflexion (-)"]
    assert all(ax.get_ylabel() == "angle [deg]" for ax in axes)
    assert axes[-1].get_xlabel().startswith("gait cycle [%]")
    knee = axes[1]
    # the reference over one cycle, in degrees against % of the cycle
    ref = next(ln for ln in knee.get_lines() if ln.get_label() == r"reference $\theta_d$")
    x, y = ref.get_xdata(), ref.get_ydata()
    assert x.min() >= 0.0 and x.max() < 100.0
    t = x / 100.0 * 1.6
    a = gait_result.arrays
    expected = np.degrees(np.interp(t, a["t"], a["theta_d"][:, 1]))
    np.testing.assert_allclose(y, expected, atol=1e-9)
    # the band: normative mean +- the documented SD, and two actual cycles
    band = knee.collections[0].get_paths()[0].vertices
    mean = next(ln for ln in knee.get_lines() if ln.get_label() == "normative mean")
    width = band[:, 1].max() - band[:, 1].min()
    assert width == pytest.approx(np.ptp(mean.get_ydata()) + 2 * GAIT_BAND_SD_DEG["knee"],
                                  abs=0.1)
    actual = [ln for ln in knee.get_lines() if ln.get_color() == "C3"]
    assert len(actual) == 2


@pytest.mark.slow
def test_every_title_names_scenario_patient_and_source(gait_result, tmp_path):
    paths = plots.write_figures(gait_result, tmp_path)
    assert GAIT_CYCLE_NAME in [p.stem for p in paths]
    tag = plots.run_title(gait_result.meta)
    assert "scenario nominal" in tag and "patient lower_limb.urdf" in tag
    assert "task walk.mot at speed x0.5" in tag
    for make in (plots.fig_tensions, plots.fig_torques, fig_gait_cycle):
        fig = make(gait_result)
        plots._title_with_run(fig, tag)
        titles = [fig.get_suptitle()] + [ax.get_title() for ax in fig.axes]
        assert any(tag in t for t in titles), make.__name__


@pytest.mark.slow
def test_no_gait_figure_without_roles(leg, tmp_path):
    res = fabricate_result(leg, duration=1.0)
    paths = plots.write_figures(res, tmp_path)
    assert GAIT_CYCLE_NAME not in [p.stem for p in paths]


def test_playback_labels_every_cable(leg, gait_result, tmp_path):
    from mbcdr_pin.viz.static_html import write_playback_html

    short = fabricate_result(leg, duration=0.5)
    short.meta = short.meta.with_values(task=gait_result.meta.task)
    html = write_playback_html(short, tmp_path / "p.html", robot=leg).read_text()
    for name in leg.cable_names:
        assert f'data-node="winch_{name}"' in html and f">{name}</div>" in html
    assert "lower_limb.urdf | walk.mot at speed x0.5" in html
