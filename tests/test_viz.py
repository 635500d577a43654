"""The viewer and the figures: colours, downsampling, the static HTML, the live server."""

from __future__ import annotations

import os
import re
import socket
import struct
import threading
import urllib.request
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from viz_fixtures import SLACK_CABLE, SLACK_WINDOW, fabricate_result  # noqa: E402

import mbcdr_pin.viz.live as live_mod  # noqa: E402
import mbcdr_pin.viz.scene as scene_mod  # noqa: E402
from mbcdr_pin.exceptions import MbcdrError, ResultError  # noqa: E402
from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.live import LiveViewer, ViewerError  # noqa: E402
from mbcdr_pin.viz.plots import FIGURE_NAMES, downsample_minmax, write_figures  # noqa: E402
from mbcdr_pin.viz.scene import (  # noqa: E402
    BLUE,
    GREY,
    RED,
    PlaybackScene,
    frame_indices,
    tension_colors,
)
from mbcdr_pin.viz.static_html import (  # noqa: E402
    SceneRecorder,
    animation_summary,
    write_playback_html,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result10(leg):
    """10 s of fabricated motion at 1 kHz."""
    return fabricate_result(leg, duration=10.0)


@pytest.fixture(scope="module")
def html10(result10, leg, tmp_path_factory) -> tuple[Path, str]:
    """The playback of result10 (its write time is benchmarks/bench_playback.py's)."""
    path = tmp_path_factory.mktemp("playback") / "playback.html"
    write_playback_html(result10, path, fps=50, robot=leg)
    return path, path.read_text(encoding="utf-8")


# ----------------------------------------------------------------------------- colours
def test_tension_colors_ends_slack_and_monotone():
    t_min, t_max = 10.0, 300.0
    assert np.allclose(tension_colors(t_min, t_min, t_max), BLUE)
    assert np.allclose(tension_colors(t_max, t_min, t_max), RED)
    assert np.allclose(tension_colors(0.5, t_min, t_max), GREY)  # slack: T < 1 N
    assert np.allclose(tension_colors(0.0, t_min, t_max), GREY)
    assert np.allclose(tension_colors(5.0, t_min, t_max), BLUE)  # taut, below t_min
    assert np.allclose(tension_colors(1e4, t_min, t_max), RED)  # clamped above t_max
    T = np.linspace(t_min, t_max, 101)
    rgb = tension_colors(T, t_min, t_max)
    assert np.all(np.diff(rgb[:, 0]) > 0)  # redder
    assert np.all(np.diff(rgb[:, 2]) < 0)  # less blue
    assert np.all(np.diff(rgb[:, 1]) <= 0)
    assert np.allclose(rgb[50], 0.5 * (np.array(BLUE) + np.array(RED)))
    # per-cable bounds broadcast over (K, m)
    per = tension_colors(np.array([[20.0, 20.0]]), np.array([20.0, 10.0]), np.array([40.0, 20.0]))
    assert np.allclose(per[0, 0], BLUE) and np.allclose(per[0, 1], RED)


def test_frame_indices_real_speed():
    t = np.arange(10001) * 1e-3
    idx = frame_indices(t, 50)
    assert idx.size == 501
    assert np.array_equal(idx, 20 * np.arange(501))
    # irregular sampling: nearest sample, monotone
    t2 = np.sort(np.random.default_rng(1).uniform(0, 2, 3000))
    idx2 = frame_indices(t2, 25)
    assert idx2.size == int((t2[-1] - t2[0]) * 25) + 1
    frame_t = t2[0] + np.arange(idx2.size) / 25
    best = np.abs(t2[None, :] - frame_t[:, None]).argmin(axis=1)
    assert np.allclose(np.abs(t2[idx2] - frame_t), np.abs(t2[best] - frame_t))
    with pytest.raises(ResultError):
        frame_indices(np.zeros(0), 50)


# ----------------------------------------------------------------------------- downsampling
def test_downsample_keeps_spikes_and_ends():
    n = 100_001
    x = np.linspace(0.0, 100.0, n)
    y = np.sin(x)
    y[51_234] = 1e3
    y[77_777] = -1e3
    xs, ys = downsample_minmax(x, y, 2000)
    assert xs.size <= 2000
    assert ys.max() == 1e3 and xs[ys.argmax()] == x[51_234]
    assert ys.min() == -1e3 and xs[ys.argmin()] == x[77_777]
    assert xs[0] == x[0] and xs[-1] == x[-1] and ys[-1] == y[-1]
    assert np.all(np.diff(xs) > 0)  # still a function of x, in order
    # every kept point is a real sample
    assert np.allclose(np.interp(xs, x, y), ys)
    # the sinusoid's envelope survives
    assert ys.max() == 1e3 and np.sort(ys)[-2] > 0.999


def test_downsample_short_lines_unchanged_and_shapes_checked():
    x = np.arange(10.0)
    xs, ys = downsample_minmax(x, x**2, 2000)
    assert xs is x or np.array_equal(xs, x)
    assert np.array_equal(ys, x**2)
    with pytest.raises(ValueError):
        downsample_minmax(x, x[:-1])


@pytest.mark.slow
def test_spike_in_result_survives_in_plotted_line(leg):
    res = fabricate_result(leg, duration=10.0, spike=555.0)
    fig = plots.fig_tensions(res)
    ax = fig.axes[0]
    actual = [ln for ln in ax.get_lines() if ln.get_label() == "actual $T$"][0]
    assert len(actual.get_ydata()) <= plots.MAX_POINTS
    assert np.max(actual.get_ydata()) == 555.0


# ----------------------------------------------------------------------------- figures
def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, f"{path.name} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


@pytest.mark.slow
def test_write_figures_all_names_valid_pngs(result10, tmp_path):
    other = fabricate_result(duration=10.0)
    other.meta = other.meta.with_values(controller="pd")
    other.arrays["theta"] = other.arrays["theta"] + 0.02
    paths = write_figures(result10, tmp_path / "figures", compare=other)
    names = [p.stem for p in paths]
    assert names == [*FIGURE_NAMES, "controller_comparison"]
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"{n}.png" for n in names)
    import matplotlib.image as mpimg

    for p in paths:
        w, h = _png_size(p)
        assert w >= 600 and h >= 400, p.name
        assert p.stat().st_size > 20_000, p.name
        img = mpimg.imread(p)
        assert img[..., :3].std() > 0.05, f"{p.name} looks blank"


@pytest.mark.slow
def test_write_figures_without_compare_and_labels(result10, tmp_path):
    paths = write_figures(result10, tmp_path)
    assert [p.stem for p in paths] == list(FIGURE_NAMES)
    fig = plots.fig_tensions(result10)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles == list(result10.meta["cable_names"])
    assert all(ax.get_ylabel() == "tension [N]" for ax in fig.axes)
    bounds = {round(ln.get_ydata()[0], 6) for ln in fig.axes[0].get_lines()
              if ln.get_label().startswith("$t_")}
    assert bounds == {10.0, 300.0}
    joints = plots.fig_joint_tracking(result10)
    assert [ax.get_title() for ax in joints.axes if ax.get_visible()] == ["hip", "knee", "ankle"]


@pytest.mark.slow
def test_write_figures_skips_missing_arrays(result10, tmp_path):
    from mbcdr_pin.sim.result import Result

    partial = Result(arrays={k: v for k, v in result10.arrays.items() if k != "tau"},
                     meta=result10.meta)
    with pytest.warns(UserWarning, match="fig5_torques"):
        paths = write_figures(partial, tmp_path)
    assert "fig5_torques" not in [p.stem for p in paths]
    assert len(paths) == len(FIGURE_NAMES) - 1


# ----------------------------------------------------------------------------- static HTML
ALLOWED_URLS = {"http://www.w3.org/1999/xhtml"}  # XML namespace names, never fetched


@pytest.mark.slow
def test_html_is_self_contained(html10):
    path, html = html10
    viewer_js = (Path(scene_mod.meshcat.__file__).parent / "viewer" / "dist" / "main.min.js")
    js = viewer_js.read_text(encoding="utf-8")
    assert js[:2000] in html and js[-2000:] in html  # meshcat's viewer inlined, whole
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.I)
    assert not re.search(r"<link[^>]*\bhref\s*=", html, re.I)
    assert not re.search(r"""\b(src|href)\s*=\s*["']?(https?:)?//""", html, re.I)
    assert not re.search(r"url\(\s*['\"]?(https?:)?//", html, re.I)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", html))
    assert urls <= ALLOWED_URLS, urls - ALLOWED_URLS
    assert "ws://" not in html.split("</script>")[-2]  # our own script connects nowhere


def test_html_size_and_frames(html10, result10):
    path, html = html10
    size_mb = path.stat().st_size / 1e6
    assert size_mb < 10.0, f"{size_mb:.2f} MB"
    summary = animation_summary(html)
    assert summary["fps"] == 50
    assert summary["options"]["play"] is True
    assert summary["options"]["repetitions"] == float("inf")  # loops by itself
    types = summary["types"]
    assert types[-1] == "set_animation" and types.count("set_animation") == 1
    assert types.index("set_transform") > max(i for i, t in enumerate(types)
                                              if t == "set_object")
    tracks = summary["tracks"]
    names = result10.meta["cable_names"]
    for name in names:
        assert tracks[f"/meshcat/cables/{name}"] == {".position": 501, ".quaternion": 501,
                                                    ".scale": 501}
        assert tracks[f"/meshcat/cables/{name}/<object>"] == {".material.color": 501}
    legs = [p for p in tracks if p.startswith("/meshcat/leg/visuals/")]
    assert sorted(legs) == sorted(f"/meshcat/leg/visuals/{g}_0"
                                  for g in ("thigh", "shank", "foot"))


def test_animation_values_match_result(leg):
    res = fabricate_result(leg, duration=2.0)
    scene = PlaybackScene(scene_mod.meshcat.Visualizer(window=SceneRecorder()), leg, res,
                          fps=50)
    anim = scene.animation().lower()
    clips = {a["path"]: a["clip"] for a in anim}
    j = SLACK_CABLE
    name = res.meta["cable_names"][j]
    colour = clips[f"/meshcat/cables/{name}/<object>"]["tracks"][0]
    values = np.array([k["value"] for k in colour["keys"]])
    idx = frame_indices(res.t, 50)
    assert np.allclose(values, tension_colors(res.T[idx, j], 10.0, 300.0), atol=1e-6)
    t_frames = np.arange(idx.size) / 50
    slack = (t_frames > SLACK_WINDOW[0] * 2.0 + 0.02) & (t_frames < SLACK_WINDOW[1] * 2.0 - 0.02)
    assert slack.any() and np.allclose(values[slack], GREY)
    # scale = cable length |A_j - B_j|, position = midpoint
    tracks = {t["name"]: np.array([k["value"] for k in t["keys"]])
              for t in clips[f"/meshcat/cables/{name}"]["tracks"]}
    A = np.asarray(res.meta["anchors"])[j]
    B = res.attach[idx, j]
    assert np.allclose(tracks[".scale"][:, 1], np.linalg.norm(A - B, axis=1), atol=1e-5)
    assert np.allclose(tracks[".position"], 0.5 * (A + B), atol=1e-5)
    # the quaternion turns the cylinder's axis (y) onto the cable
    q = tracks[".quaternion"]
    axis = np.array([scene_mod._quat_matrix(qk)[:, 1] for qk in q])
    u = (A - B) / np.linalg.norm(A - B, axis=1, keepdims=True)
    assert np.allclose(np.abs(np.sum(axis * u, axis=1)), 1.0, atol=1e-5)
    # and it moves smoothly from frame to frame (no flip between y -> u and y -> -u)
    assert np.all(np.abs(np.sum(q[1:] * q[:-1], axis=1)) > 0.99)
    assert np.all(np.sum(axis[1:] * axis[:-1], axis=1) > 0.99)


def test_scene_uses_the_recorded_cables(leg):
    """A Result made with another cable layout (here 2 cables) plays with its own cables."""
    from mbcdr_pin.sim.result import Result

    res = fabricate_result(leg, duration=0.4)
    arrays = dict(res.arrays)
    for key in ("T", "T_d", "attach"):
        arrays[key] = arrays[key][:, :2]
    meta = dict(res.meta, anchors=res.meta["anchors"][:2], cable_names=["a", "b"])
    meta.pop("t_min")
    scene = PlaybackScene(scene_mod.meshcat.Visualizer(window=SceneRecorder()), leg,
                          Result(arrays=arrays, meta=meta), fps=50)
    scene.build()
    clips = {a["path"] for a in scene.animation().lower()}
    assert {"/meshcat/cables/a", "/meshcat/cables/b"} <= clips
    assert not any("thigh_front" in c or "toe" in c for c in clips if "cables" in c)
    assert np.all(np.isfinite(scene.t_min)) and np.all(scene.t_min <= scene.t_max)


def _children() -> set[int]:
    """Process ids whose parent is this process (Linux /proc; psutil elsewhere)."""
    me = os.getpid()
    if Path("/proc/self/stat").exists():
        out = set()
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    stat = Path(f"/proc/{entry}/stat").read_text()
                except OSError:
                    continue
                if int(stat.rsplit(")", 1)[1].split()[1]) == me:
                    out.add(int(entry))
        return out
    psutil = pytest.importorskip("psutil")
    return {p.pid for p in psutil.Process(me).children()}


def test_static_export_starts_no_server(leg, tmp_path, monkeypatch):
    import warnings

    with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated eventloop module
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat.servers.zmqserver as zmqserver

    def forbidden(*args, **kwargs):
        raise AssertionError("a meshcat server was started for a static export")

    monkeypatch.setattr(zmqserver, "start_zmq_server_as_subprocess", forbidden)
    monkeypatch.setattr(scene_mod.meshcat.visualizer, "start_zmq_server_as_subprocess",
                        forbidden)
    before = _children()
    threads = {t.name for t in threading.enumerate()}
    write_playback_html(fabricate_result(leg, duration=0.5), tmp_path / "p.html", robot=leg)
    assert _children() - before == set()
    assert {t.name for t in threading.enumerate()} - threads == set()


def test_write_playback_from_saved_result(leg, tmp_path):
    res = fabricate_result(leg, duration=0.4)
    saved = res.save(tmp_path / "result.npz")
    out = write_playback_html(saved, tmp_path / "out" / "playback.html", fps=25)
    assert out.is_file()
    assert animation_summary(out.read_text())["fps"] == 25


def test_long_runs_are_recorded_at_a_lower_rate(leg, tmp_path):
    res = fabricate_result(leg, duration=2.0)
    with pytest.warns(UserWarning, match="frames/s"):
        out = write_playback_html(res, tmp_path / "p.html", fps=50, robot=leg, max_frames=41)
    summary = animation_summary(out.read_text())
    assert summary["fps"] == pytest.approx(20.0)
    assert max(n for tr in summary["tracks"].values() for n in tr.values()) == 41


# ----------------------------------------------------------------------------- live viewer
def test_serve_missing_or_corrupt_result(tmp_path):
    with pytest.raises(ResultError):
        live_mod.serve(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ResultError):
        live_mod.serve(bad)
    assert issubclass(ResultError, MbcdrError)


@pytest.mark.slow
def test_live_viewer_local_only_and_plays(leg):
    res = fabricate_result(leg, duration=0.3)
    with LiveViewer() as live:
        assert live.zmq_url.startswith("tcp://127.0.0.1:")
        assert live.web_url == f"http://127.0.0.1:{live.port}/static/"
        addresses = live.listening()
        assert addresses and all(addr == "127.0.0.1" for addr, _ in addresses)
        with urllib.request.urlopen(live.web_url, timeout=5) as reply:
            assert reply.status == 200 and b"MeshCat" in reply.read()
        scene = PlaybackScene(live.vis, leg, res, fps=50)
        scene.build()
        live_mod.play_live(scene, loop=False)
        node = live.bridge.tree["meshcat"]["cables"][res.meta["cable_names"][0]]
        assert node.object is not None and node.transform is not None
        assert len(node.properties) == 1  # only the latest colour is kept

        # the same port again: a clear error, not a traceback from tornado
        with pytest.raises(ViewerError, match=str(live.port)):
            LiveViewer(port=live.port)
    assert not live._thread.is_alive()
    assert "meshcat-server" not in {t.name for t in threading.enumerate()}


def test_live_viewer_next_free_port():
    with LiveViewer() as first, LiveViewer() as second:
        assert first.port != second.port
        for live in (first, second):
            with socket.create_connection(("127.0.0.1", live.port), timeout=5):
                pass


def test_serve_stops_cleanly_on_ctrl_c(leg, tmp_path, monkeypatch, capsys):
    saved = fabricate_result(leg, duration=0.2).save(tmp_path / "r.npz")

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(live_mod, "play_live", interrupt)
    live_mod.serve(saved, robot=leg)
    out = capsys.readouterr().out
    assert re.search(r"http://127\.0\.0\.1:\d+/static/", out)
    assert "stopped" in out
    assert "meshcat-server" not in {t.name for t in threading.enumerate()}
