"""A layout engine for the run's figures: margins from the text they hold, without
measuring it.

Matplotlib's constrained layout measures every tick label, axis label and title of a
figure twice before the draw measures them again: on the run's figures that was about
60 % of their drawing time (``benchmarks/bench_demo.py``; the CHANGELOG quotes it).
:class:`FixedMargins` sets the same kind of margins from what is known before drawing:
the number of lines of the titles and labels, the font sizes, and the widest tick label
the axis's own locator and formatter give (a count of characters, not a measured
extent). The figures are grids of subplots from one ``subplots`` call, which is all it
handles. ``tests/test_viz.py`` checks on drawn figures that no text leaves the figure
and that no axes' labels run into another axes.
"""

from __future__ import annotations

from typing import Any

from matplotlib.font_manager import FontProperties
from matplotlib.layout_engine import LayoutEngine

__all__ = ["FixedMargins", "fixed_titles"]

#: the width of a tick label's character, in ems (digits, sign and point: 0.6 in
#: DejaVu Sans), with a margin for the widest of them
_CHAR_EM = 0.62
#: the height of a line of text, in ems
_LINE_EM = 1.3
#: the space around the figure's edge and between text blocks [pt]
_PAD = 6.0


def fixed_titles() -> Any:
    """A context in which new axes put their titles at the top edge plus the title pad,
    without Matplotlib's search for the tick labels above (which measures the axis, as
    the constrained layout does): the run's figures have no tick labels above their
    axes, and :class:`FixedMargins` leaves room for the offset text."""
    import matplotlib

    return matplotlib.rc_context({"axes.titley": 1.0})


def _size(value: Any) -> float:
    return float(FontProperties(size=value).get_size_in_points())


def _lines(text: str) -> int:
    return text.count("\n") + 1 if text else 0


class FixedMargins(LayoutEngine):
    """Margins [pt] from the titles, labels and tick labels of the figure's axes, set
    at each draw with ``subplots_adjust`` (module docs)."""

    _adjust_compatible = True
    _colorbar_gridspec = True

    def execute(self, fig: Any) -> None:
        axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_subplotspec()]
        if not axes:
            return
        gs = axes[0].get_subplotspec().get_gridspec()
        rows, cols = gs.get_geometry()
        w_pt, h_pt = fig.get_figwidth() * 72.0, fig.get_figheight() * 72.0
        tick = _size("medium")
        sup = fig.get_suptitle()
        sup_size = fig._suptitle.get_fontsize() if sup and fig._suptitle is not None else 0.0

        def title_pt(ax: Any) -> float:
            t = ax.get_title()
            return _lines(t) * _LINE_EM * ax.title.get_fontsize() + _PAD if t else 0.0

        def xlabel_pt(ax: Any) -> float:
            shown = ax.xaxis.get_tick_params().get("labelbottom", True)
            h = _LINE_EM * tick + 3.5 + _PAD if shown else 0.0
            lab = ax.get_xlabel()
            return h + (_lines(lab) * _LINE_EM * tick if lab else 0.0)

        def ylabel_pt(ax: Any) -> float:
            lab = ax.get_ylabel()
            return _ytick_width(ax, tick) + 3.5 + _PAD + \
                (_lines(lab) * _LINE_EM * tick + _PAD if lab else 0.0)

        def span(ax: Any) -> tuple[range, range]:
            ss = ax.get_subplotspec()
            return ss.rowspan, ss.colspan

        top_row = [ax for ax in axes if span(ax)[0].start == 0]
        bottom_row = [ax for ax in axes if span(ax)[0].stop == rows]
        first_col = [ax for ax in axes if span(ax)[1].start == 0]
        top = _PAD + (_lines(sup) * _LINE_EM * sup_size + _PAD if sup else 0.0) + \
            max((title_pt(ax) for ax in top_row), default=0.0)
        # the offset text ("1e-5") sits above an axes, under its title
        top += _LINE_EM * tick if any(_has_offset(ax) for ax in top_row) else 0.0
        bottom = _PAD + max((xlabel_pt(ax) for ax in bottom_row), default=0.0)
        left = _PAD + max((ylabel_pt(ax) for ax in first_col), default=0.0)
        right = _PAD + 0.5 * tick * _CHAR_EM * 4     # the last x tick label's half
        gap_h = max((title_pt(ax) + (_LINE_EM * tick if _has_offset(ax) else 0.0)
                     for ax in axes if span(ax)[0].start > 0), default=0.0) + \
            max((xlabel_pt(ax) for ax in axes if span(ax)[0].stop < rows), default=0.0) + \
            _PAD
        gap_w = max((ylabel_pt(ax) for ax in axes if span(ax)[1].start > 0),
                    default=0.0) + right
        ax_h = (h_pt - top - bottom - (rows - 1) * gap_h) / rows
        ax_w = (w_pt - left - right - (cols - 1) * gap_w) / cols
        if ax_h <= 0 or ax_w <= 0:
            return                          # too small a figure: leave it as it is
        fig.subplots_adjust(left=left / w_pt, right=1.0 - right / w_pt,
                            bottom=bottom / h_pt, top=1.0 - top / h_pt,
                            hspace=gap_h / ax_h if rows > 1 else 0.0,
                            wspace=gap_w / ax_w if cols > 1 else 0.0)


def _tick_labels(axis: Any) -> list[str]:
    lo, hi = sorted(axis.get_view_interval())
    eps = 1e-9 * max(1.0, abs(hi - lo))
    locs = [v for v in axis.get_major_locator()() if lo - eps <= v <= hi + eps]
    return list(axis.get_major_formatter().format_ticks(locs)) if locs else []


def _ytick_width(ax: Any, size: float) -> float:
    """The widest y tick label [pt] (its characters counted)."""
    labels = _tick_labels(ax.yaxis)
    return max((len(s) for s in labels), default=0) * _CHAR_EM * size


def _has_offset(ax: Any) -> bool:
    """The y axis shows an offset or a power of ten above it."""
    _tick_labels(ax.yaxis)                  # sets the formatter's offset
    fmt = ax.yaxis.get_major_formatter()
    get = getattr(fmt, "get_offset", None)
    return bool(get()) if get is not None else False
