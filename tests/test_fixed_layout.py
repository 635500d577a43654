"""The figures' fixed margins (viz/fixed_layout.py): on drawn figures of real runs, of the
leg and of models that are not, no text leaves the figure and no axes' text runs into
another axes or its text."""

from __future__ import annotations

import functools

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from problems import generic_robot, leg_robot  # noqa: E402

from mbcdr_pin.sim.options import merge_options  # noqa: E402
from mbcdr_pin.sim.scenarios import run_scenario  # noqa: E402
from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.fixed_layout import FixedMargins  # noqa: E402
from mbcdr_pin.viz.gait_figures import fig_gait_cycle  # noqa: E402


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("leg", "arm2_6c", "leg4_abduction"):
        robot = leg_robot() if name == "leg" else generic_robot(name)
        opts = merge_options(robot, "nominal", {"duration": 0.6})
        out[name] = run_scenario(robot, opts)[0].result
    robot = generic_robot("planar_2r")
    opts = merge_options(robot, "convergence", {"duration": 0.6})
    out["planar_2r"] = run_scenario(robot, opts)[0].result
    out["planar_2r_pd"] = run_scenario(robot, opts, controller="pd")[0].result
    return out


def _boxes(ax, r):
    """What an axes draws outside its area: each axis's tick labels, label and offset
    text (``Axis.get_tightbbox``), and its titles."""
    out = [ax.xaxis.get_tightbbox(r), ax.yaxis.get_tightbbox(r)]
    out += [t.get_window_extent(r) for t in (ax.title, ax._left_title, ax._right_title)
            if t.get_visible() and t.get_text().strip()]
    return [b for b in out if b is not None and b.width > 0 and b.height > 0]


def _check(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    box = fig.bbox
    axes = [ax for ax in fig.axes if ax.get_visible()]
    texts = [t.get_window_extent(r) for t in fig.texts
             if t.get_visible() and t.get_text().strip()]
    for bb in texts + [ax.get_tightbbox(r) for ax in axes]:
        assert bb.x0 >= box.x0 - 1 and bb.x1 <= box.x1 + 1 and bb.y0 >= box.y0 - 1 \
            and bb.y1 <= box.y1 + 1, f"{bb} leaves the figure {box}"
    for a in axes:
        mine = _boxes(a, r)
        for b in axes:
            if b is a:
                continue
            area = b.get_window_extent(r)
            for bb in mine:
                assert not bb.overlaps(area), \
                    f"a label of {a.get_title()!r} runs into the axes {b.get_title()!r}"
                for other in _boxes(b, r):
                    assert not bb.overlaps(other), \
                        f"labels of {a.get_title()!r} and {b.get_title()!r} overlap"
        for t in texts:                     # the suptitle clears every axes' text
            for bb in mine:
                assert not t.overlaps(bb), f"the figure's title runs into {a.get_title()!r}"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["leg", "arm2_6c", "leg4_abduction", "planar_2r"])
def test_no_text_is_clipped_or_overlaps(runs, name):
    res = runs[name]
    makers = dict(plots._FIGURES)
    if "ee" not in res.arrays:
        makers.pop("fig3_end_effector_path")
    if name == "leg":
        makers["gait_cycle"] = fig_gait_cycle
    if name == "planar_2r":
        makers["comparison"] = functools.partial(plots.fig_controller_comparison,
                                                 compare=runs["planar_2r_pd"])
    for fig_name, make in makers.items():
        with plots.fixed_titles():
            fig = make(res)
        assert isinstance(fig.get_layout_engine(), FixedMargins), fig_name
        plots._title_with_run(fig, plots.run_title(res.meta))
        _check(fig)
