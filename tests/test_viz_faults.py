"""The faults in the views: the playback's fault marker, broken cable and supervisor state,
and the figures' fault window, on fabricated Results (no simulator involved)."""

from __future__ import annotations

import base64
import json
import re

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from problems import generic_robot  # noqa: E402
from viz_fixtures import fabricate_result  # noqa: E402

import mbcdr_pin.viz.live as live_mod  # noqa: E402
import mbcdr_pin.viz.scene as scene_mod  # noqa: E402
from mbcdr_pin.sim.result import Result  # noqa: E402
from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.fault_marks import fault_marks  # noqa: E402
from mbcdr_pin.viz.scene import (  # noqa: E402
    BROKEN_RGB,
    BROKEN_WIDTH,
    PlaybackScene,
    frame_indices,
    tension_colors,
)
from mbcdr_pin.viz.static_html import SceneRecorder, write_playback_html  # noqa: E402

FPS = 50.0
#: The fault, the supervisor's trip (2 ms later), its safe hold (1 ms later), its stop [s].
T_FAULT, T_STOP = 1.205, 1.6
T_TRIP, T_HOLD = T_FAULT + 0.002, T_FAULT + 0.003
BROKEN = 3  # the leg's heel
#: The time-series figures, and the figure with no time axis.
TIME_FIGURES = [f for name, f in plots._FIGURES.items() if name != "fig3_end_effector_path"]


def with_faults(res: Result, j: int, *, t_fault: float = T_FAULT, stop: float | None = T_STOP,
                extra: list[dict] | None = None) -> Result:
    """``res`` with cable ``j`` broken at ``t_fault`` and the supervisor's record of it:
    running, the trip 2 ms later (protective stop, one tick), safe hold, stopped at
    ``stop`` (never when None)."""
    trip, hold = t_fault + 0.002, t_fault + 0.003
    t = res.t
    names = res.meta["cable_names"]
    T = res.arrays["T"].copy()
    T[t >= t_fault - 1e-9, j] = 0.0  # a broken cable carries nothing
    code = np.zeros(t.size, dtype=np.int8)
    code[t >= trip - 1e-9] = 1
    code[t >= hold - 1e-9] = 2
    events = [{"t": trip, "kind": "tension", "source": names[j],
               "detail": "load cell reads 0.0 N", "state": "protective_stop"},
              {"t": hold, "kind": "state", "source": "supervisor", "detail": "hold",
               "state": "safe_hold"}]
    if stop is not None:
        code[t >= stop - 1e-9] = 4
        events.append({"t": stop, "kind": "state", "source": "supervisor",
                       "detail": "at rest", "state": "stopped"})
    faults = [{"kind": "cable-break", "t_s": t_fault, "cable": names[j], "cable_index": j,
               "size": None, "injected_s": t_fault}, *(extra or [])]
    meta = dict(res.meta, faults=faults, safety={
        "events": events, "trip_time_s": trip, "stop_time_s": stop,
        "final_state": "stopped" if stop is not None else "safe_hold"})
    return Result(arrays=dict(res.arrays, T=T, safety_state=code), meta=meta)


@pytest.fixture(scope="module")
def plain(leg) -> Result:
    return fabricate_result(leg, duration=2.0)


@pytest.fixture(scope="module")
def faulted(plain) -> Result:
    return with_faults(plain, BROKEN)


def _tracks(html: str) -> dict[str, dict[str, np.ndarray]]:
    """The recorded animation of a playback page: ``{path: {track: values (F, ...)}}``."""
    import umsgpack

    start = html.index("var mbcdrCommands = [") + len("var mbcdrCommands = [")
    body = html[start:html.index("];", start)]
    for s in body.split(","):
        cmd = umsgpack.unpackb(base64.b64decode(s.strip().strip('"'))) if s.strip() else {}
        if cmd.get("type") == "set_animation":
            return {a["path"]: {t["name"]: np.array([k["value"] for k in t["keys"]])
                                for t in a["clip"]["tracks"]} for a in cmd["animations"]}
    raise AssertionError("the page has no animation")


def _legend(html: str) -> str:
    start = html.index('<div id="mbcdr-legend">')
    return html[start:html.index("</div>", start)]


def _fault_spans(ax) -> list[tuple[float, float]]:
    """The x-extents [s] of the patches labelled as the fault window on ``ax``."""
    out = []
    for p in ax.patches:
        if p.get_label().startswith("fault: "):
            xy = p.get_patch_transform().transform(p.get_path().vertices)
            out.append((float(xy[:, 0].min()), float(xy[:, 0].max())))
    return out


def _trip_lines(ax) -> list[float]:
    return [float(ln.get_xdata()[0]) for ln in ax.get_lines()
            if ln.get_label().startswith("supervisor trip")
            and np.ptp(np.asarray(ln.get_xdata(), float)) == 0.0]


# ----------------------------------------------------------------------------- reading
def test_marks_from_a_faulted_result(faulted):
    marks = fault_marks(faulted)
    assert [f.label for f in marks.faults] == ["cable-break of heel at 1.205 s"]
    assert marks.window(2.0) == (T_FAULT, T_STOP)
    assert marks.trip_s == T_TRIP and marks.trip_reason == "tension, heel"
    expected = ((0.0, "running"), (T_TRIP, "protective_stop"), (T_HOLD, "safe_hold"),
                (T_STOP, "stopped"))
    assert [s for _, s in marks.states] == [s for _, s in expected]
    assert np.allclose([t for t, _ in marks.states], [t for t, _ in expected], atol=1e-9)
    # without the per-tick array (an older Result): the same changes from the events
    arrays = {k: v for k, v in faulted.arrays.items() if k != "safety_state"}
    assert fault_marks(Result(arrays=arrays, meta=faulted.meta)).states == expected
    # the figures' reading skips the states (and the supervisor's import)
    assert fault_marks(faulted, states=False).states == ()


def test_marks_window_to_the_end_and_unapplied_faults(plain):
    late = {"kind": "e-stop", "t_s": 9.0, "cable": None, "cable_index": None, "size": None,
            "injected_s": None}  # scheduled after the end of the run: never applied
    marks = fault_marks(with_faults(plain, 0, stop=None, extra=[late]))
    assert [f.kind for f in marks.faults] == ["cable-break"]
    assert marks.stop_s is None and marks.window(2.0) == (T_FAULT, 2.0)
    assert "supervisor trip at 1.207 s (tension, thigh_back)" in marks.lines()


def test_marks_of_results_without_the_keys(plain):
    assert fault_marks(plain).empty  # no faults, no safety: an old Result
    # the supervisor off: the array is recorded (zeros), but there is no supervisor
    off = Result(arrays=dict(plain.arrays, safety_state=np.zeros(plain.t.size, np.int8)),
                 meta=plain.meta)
    assert fault_marks(off).empty and fault_marks(off).lines() == []
    # the supervisor on, nothing happened: one state, no fault window
    quiet = Result(arrays=off.arrays, meta=dict(plain.meta, faults=[], safety={
        "events": [], "trip_time_s": None, "stop_time_s": None, "final_state": "running"}))
    marks = fault_marks(quiet)
    assert marks.states == ((0.0, "running"),) and marks.window(2.0) is None


# ----------------------------------------------------------------------------- playback
def test_playback_marks_the_fault_and_the_broken_cable(faulted, leg, tmp_path):
    html = write_playback_html(faulted, tmp_path / "p.html", fps=FPS, robot=leg).read_text()
    legend = _legend(html)
    assert "fault: cable-break of heel at 1.205 s" in legend
    assert 'data-t="1.205000"' in legend  # the marker turns red from the fault's time on
    assert "heel broken at 1.205 s (drawn thin and dark grey: no tension)" in legend
    assert "trip at 1.207 s (tension, heel)" in legend
    assert re.search(r'supervisor: <b id="mbcdr-safety">running</b>', legend)
    # the state per frame: the script's data is the record's changes
    data = json.loads(re.search(r"var data = (\{.*?\});", html).group(1))
    assert [s for _, s in data["states"]] == ["running", "protective_stop", "safe_hold",
                                              "stopped"]
    assert np.allclose([t for t, _ in data["states"]], [0.0, T_TRIP, T_HOLD, T_STOP])

    tracks = _tracks(html)
    idx = frame_indices(faulted.t, FPS)
    after = np.arange(idx.size) / FPS >= T_FAULT
    assert after.any() and (~after).any()
    for j, name in enumerate(faulted.meta["cable_names"]):
        rgb = tracks[f"/meshcat/cables/{name}/<object>"][".material.color"]
        scale = tracks[f"/meshcat/cables/{name}"][".scale"]
        tension = tension_colors(faulted.T[idx, j], 10.0, 300.0)
        if j == BROKEN:  # dark grey and thin from the fault on, as before until then
            assert np.allclose(rgb[after], BROKEN_RGB, atol=1e-6)
            assert np.allclose(scale[after][:, [0, 2]], BROKEN_WIDTH, atol=1e-6)
            assert np.allclose(rgb[~after], tension[~after], atol=1e-6)
            assert np.allclose(scale[~after][:, [0, 2]], 1.0)
            assert not np.any(np.all(np.isclose(rgb[~after], BROKEN_RGB, atol=1e-3), axis=1))
        else:
            assert np.allclose(rgb, tension, atol=1e-6)
            assert np.allclose(scale[:, [0, 2]], 1.0)


def test_live_viewer_draws_the_broken_cable_and_prints_the_fault(faulted, leg, tmp_path,
                                                                 monkeypatch, capsys):
    scene = PlaybackScene(scene_mod.meshcat.Visualizer(window=SceneRecorder()), leg, faulted,
                          fps=FPS)
    k_before = int(np.floor(T_FAULT * FPS))
    k_after = k_before + 1
    for k, width in ((k_before, 1.0), (k_after, BROKEN_WIDTH)):  # show(k) poses with these
        R = scene.cable_transform(BROKEN, k)[:3, :3]
        assert np.allclose(np.linalg.norm(R, axis=0)[[0, 2]], width)
    assert np.allclose(scene.cable_rgb(k_after)[BROKEN], BROKEN_RGB)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(live_mod, "play_live", interrupt)
    live_mod.serve(faulted.save(tmp_path / "r.npz"), robot=leg)
    out = capsys.readouterr().out
    assert "mbcdr view: fault: cable-break of heel at 1.205 s" in out
    assert "running since 0 s \u2192 protective_stop since 1.207 s" in out


@pytest.mark.slow
@pytest.mark.parametrize("case", ["old", "supervisor off", "supervisor quiet"])
def test_results_without_faults_render_as_before(plain, leg, tmp_path, case):
    arrays, meta = dict(plain.arrays), dict(plain.meta)
    if case != "old":
        arrays["safety_state"] = np.zeros(plain.t.size, np.int8)
    if case == "supervisor quiet":
        meta.update(faults=[], safety={"events": [], "trip_time_s": None,
                                       "stop_time_s": None, "final_state": "running"})
    res = Result(arrays=arrays, meta=meta)
    html = write_playback_html(res, tmp_path / "p.html", fps=FPS, robot=leg).read_text()
    legend = _legend(html)
    assert "fault:" not in legend and "broken" not in legend
    assert ('id="mbcdr-safety"' in legend) == (case == "supervisor quiet")
    widths = [v[".scale"][:, [0, 2]] for p, v in _tracks(html).items()
              if p.startswith("/meshcat/cables/") and ".scale" in v]
    assert widths and all(np.allclose(w, 1.0) for w in widths)
    for make in TIME_FIGURES:
        fig = make(res)
        assert not any(_fault_spans(ax) or _trip_lines(ax) for ax in fig.axes)
    assert fault_marks(res).window(2.0) is None


# ----------------------------------------------------------------------------- figures
@pytest.mark.parametrize("stop", [T_STOP, None])
def test_figures_shade_the_fault_window(plain, stop):
    res = with_faults(plain, BROKEN, stop=stop)
    end = T_STOP if stop is not None else float(res.t[-1])
    figures = [make(res) for make in TIME_FIGURES]
    figures.append(plots.fig_controller_comparison(res, plain))
    for fig in figures:
        axes = [ax for ax in fig.axes if ax.get_visible()]
        for ax in axes:
            assert _fault_spans(ax) == [pytest.approx((T_FAULT, end))], fig.get_suptitle()
            assert _trip_lines(ax) == [pytest.approx(T_TRIP)]
        legends = [ax.get_legend() for ax in axes if ax.get_legend() is not None]
        assert legends
        texts = [t.get_text() for lg in legends for t in lg.get_texts()]
        until = "to the stop at 1.600 s" if stop is not None else "to the end (no stop)"
        assert f"fault: cable-break of heel at 1.205 s, {until}" in texts
        assert "supervisor trip at 1.207 s" in texts
    # the path figure has no time axis: nothing shaded
    path = plots.fig_end_effector_path(res)
    assert not any(_fault_spans(ax) for ax in path.axes)


# ----------------------------------------------------------------------------- another model
def arm_result(duration: float = 1.0, dt: float = 2e-3) -> tuple[Result, object]:
    """A fabricated Result of the 2-link arm on 6 cables (tests/models/arm2_6c)."""
    arm = generic_robot("arm2_6c")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    home = np.array([0.0, 0.3])
    theta = home + 0.2 * np.sin(2.0 * np.pi * t / duration)[:, None] * np.array([1.0, -0.5])
    attach = np.stack([arm.update(th).B for th in theta])
    m = arm.n_cables
    T = 80.0 + 30.0 * np.sin(2.0 * np.pi * t[:, None] / duration + np.arange(m))
    zeros = np.zeros((t.size, m))
    arrays = {"t": t, "theta": theta, "theta_d": theta, "q": zeros, "q_d": zeros, "e": zeros,
              "tau": 0.025 * T, "T": T, "T_d": T, "attach": attach}
    meta = {"joint_names": list(arm.joint_names), "cable_names": list(arm.cable_names),
            "t_min": 10.0, "t_max": 300.0, "anchors": arm.anchors.tolist(),
            "urdf": str(arm.urdf_path), "controller": "smc", "scenario": "fabricated arm"}
    return Result(arrays=arrays, meta=meta), arm


@pytest.mark.slow
def test_arm_with_a_broken_cable_and_an_e_stop(tmp_path):
    base, arm = arm_result()
    j = base.meta["cable_names"].index("fore_top")
    e_stop = {"kind": "e-stop", "t_s": 0.4, "cable": None, "cable_index": None, "size": None,
              "injected_s": 0.4}
    load = {"kind": "load-cell-bias", "t_s": 0.1, "cable": "upper_low", "cable_index": 2,
            "size": 30.0, "injected_s": 0.1}
    res = with_faults(base, j, t_fault=0.3, stop=0.8, extra=[e_stop, load])
    html = write_playback_html(res, tmp_path / "arm.html", fps=FPS, robot=arm).read_text()
    legend = _legend(html)
    for text in ("fault: load-cell-bias of upper_low (+30 N) at 0.100 s",
                 "fault: cable-break of fore_top at 0.300 s", "fault: e-stop at 0.400 s",
                 "fore_top broken at 0.300 s"):
        assert text in legend
    tracks = _tracks(html)
    after = np.arange(frame_indices(res.t, FPS).size) / FPS >= 0.3
    for name in base.meta["cable_names"]:
        rgb = tracks[f"/meshcat/cables/{name}/<object>"][".material.color"]
        broken = np.all(np.isclose(rgb, BROKEN_RGB, atol=1e-6), axis=1)
        assert np.array_equal(broken, after if name == "fore_top" else np.zeros_like(after))
    # the window opens at the first fault (the load cell's bias), to the stop
    for fig in (plots.fig_tensions(res), plots.fig_joint_tracking(res)):
        for ax in (a for a in fig.axes if a.get_visible()):
            assert _fault_spans(ax) == [pytest.approx((0.1, 0.8))]
