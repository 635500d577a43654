r"""The playback as one self-contained HTML file: no server, no network.

:func:`write_playback_html` records a meshcat :class:`~meshcat.animation.Animation` of the
:class:`~mbcdr_pin.viz.scene.PlaybackScene` at ``fps`` frames per second of the Result's
time (real speed, looped) and writes the page returned by meshcat's
``Visualizer.static_html()``, with meshcat's viewer inlined. No meshcat server is
started: the Visualizer talks to a :class:`SceneRecorder`, an in-memory stand-in for
meshcat's ZMQ window.

Two differences from meshcat's own ``static_html()`` page, on purpose: the commands run in a
fixed order (objects, then properties and transforms, then the animation) and synchronously.
meshcat's page decodes each command with an asynchronous ``fetch`` and puts the animation
first, so a colour track (``.material.color`` of a cable's mesh) can bind before its mesh
exists and then stays dead.
"""

from __future__ import annotations

import base64
import json
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import umsgpack

from ..files import atomic_write_text
from ..model.robot import CableRobot
from ..sim.result import SLACK_TENSION, Result
from .fault_marks import since
from .scene import (
    ACTUAL_PATH_RGB,
    BLUE,
    BROKEN_RGB,
    DESIRED_PATH_RGB,
    GREY,
    RED,
    PlaybackScene,
    _as_result,
    _css,
    _escape,
    robot_for_result,
)

__all__ = ["ANIMATION_BYTES", "MAX_FRAMES", "SceneRecorder", "animation_summary",
           "frame_bytes", "write_playback_html"]

#: Frames recorded at most in a static playback (about 1 kB each on the shipped leg).
MAX_FRAMES = 8000
#: The animation's share of the page at most [B] (frames times :func:`frame_bytes`); the
#: rest is meshcat's viewer (0.85 MB) and the robot's meshes.
ANIMATION_BYTES = 10 * 2**20


def frame_bytes(links: int, cables: int) -> int:
    """An upper estimate of one frame's bytes in the page: per key of each track about
    20 bytes of msgpack framing plus 5 per single-precision value, base64 (4/3). A link
    has a position and a quaternion (7 values), a cable also a scale and a colour (13)."""
    tracks, values = 2 * links + 4 * cables, 7 * links + 13 * cables
    return int(math.ceil(4.0 / 3.0 * (20 * tracks + 5 * values)))


class SceneRecorder:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene in memory, no server.

    ``meshcat.Visualizer(window=SceneRecorder())`` accepts every command (``set_object``,
    ``set_transform``, ``set_property``, ``set_animation``, ``delete``) and keeps the
    latest state of each node, as meshcat's server does. :meth:`get_scene` (what
    ``Visualizer.static_html()`` calls) returns the standalone HTML page.
    """

    def __init__(self, title: str = "mbcdr playback", overlay: str = "") -> None:
        self.title = title
        self.overlay = overlay
        self.objects: dict[str, bytes] = {}
        self.properties: dict[tuple[str, str], bytes] = {}
        self.transforms: dict[str, bytes] = {}
        self.animation: bytes | None = None
        self.web_url = ""

    def send(self, command: Any) -> None:
        data = command.lower()
        kind, path = data["type"], data.get("path", "")
        # Animation keys in single precision (about 0.1 um on a 1 m scene): a third smaller.
        packed = umsgpack.packb(data, force_float_precision="single") \
            if kind == "set_animation" else umsgpack.packb(data)
        if kind == "set_object":
            self.objects.pop(path, None)  # re-insert: keep creation order
            self.objects[path] = packed
            for key in [k for k in self.properties if k[0] == path]:
                del self.properties[key]
        elif kind == "set_transform":
            self.transforms[path] = packed
        elif kind == "set_property":
            self.properties[(path, data["property"])] = packed
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            prefix = path.rstrip("/") + "/"
            for store in (self.objects, self.transforms):
                for name in [k for k in store if k == path or k.startswith(prefix)]:
                    del store[name]
            for key in [k for k in self.properties
                        if k[0] == path or k[0].startswith(prefix)]:
                del self.properties[key]
        else:
            raise ValueError(f"meshcat command '{kind}' cannot be recorded")

    def commands(self) -> list[bytes]:
        """The msgpack commands in the order the page runs them."""
        out = list(self.objects.values()) + list(self.properties.values())
        out += list(self.transforms.values())
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        """The standalone HTML page: meshcat's viewer inlined, then the commands."""
        viewer_js = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
        js = viewer_js.read_text(encoding="utf-8")
        if "</script" in js:  # would end the inline script early
            raise RuntimeError(f"{viewer_js} cannot be inlined: it contains '</script'")
        encoded = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"'
                             for c in self.commands())
        return _PAGE.format(title=_escape(self.title), overlay=self.overlay,
                            n=len(self.commands())) \
            .replace("@VIEWER_JS@", js).replace("@COMMANDS@", encoded)

    # ViewerWindow's other methods, for a Visualizer that is asked for them
    def connect_zmq(self) -> None:  # pragma: no cover - nothing to connect
        pass

    def close(self) -> None:
        pass


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#mbcdr-legend {{ position: absolute; left: 10px; bottom: 10px; padding: 6px 9px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 12px;
  color: #222; line-height: 1.5; pointer-events: none; }}
#mbcdr-legend .bar {{ display: inline-block; width: 90px; height: 9px;
  vertical-align: middle; background: linear-gradient(to right, {blue}, {red}); }}
#mbcdr-legend .sw {{ display: inline-block; width: 18px; height: 4px;
  vertical-align: middle; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{overlay}
<!-- meshcat's viewer (meshcat-python, MIT licence), inlined: no network needed -->
<script>
@VIEWER_JS@
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var mbcdrCommands = [
@COMMANDS@
];
(function () {{
  // Run the {n} recorded meshcat commands in order, synchronously.
  for (var i = 0; i < mbcdrCommands.length; i++) {{
    var raw = atob(mbcdrCommands[i]);
    var bytes = new Uint8Array(raw.length);
    for (var j = 0; j < raw.length; j++) {{ bytes[j] = raw.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
  // the scene is built: say so on the page (a test or a script may wait on it)
  document.body.setAttribute("data-mbcdr-commands", String(mbcdrCommands.length));
  var clock = document.getElementById("mbcdr-time");
  if (clock) {{
    setInterval(function () {{
      clock.textContent = viewer.animator.time.toFixed(2);
    }}, 100);
  }}
}})();
</script>
</body>
</html>
"""


_PAGE = _PAGE.replace("{blue}", _css(BLUE)).replace("{red}", _css(RED))


def _overlay(result: Result, scene: PlaybackScene, note: str = "") -> str:
    meta = result.meta
    lo, hi = float(np.min(scene.t_min)), float(np.max(scene.t_max))
    ctrl = meta.controller_name
    title = " / ".join(str(v) for v in (ctrl, meta.run or meta.scenario) if v)
    task: Mapping[str, Any] = meta.task if isinstance(meta.task, Mapping) else {}
    what = " | ".join(p for p in (
        Path(str(meta.urdf)).name if meta.urdf else "",
        (Path(str(task["source"])).name if task.get("kind") == "trajectory" else
         str(task.get("kind") or "")) + (f" at speed x{float(task['speed']):g}"
                                         if task.get("speed") not in (None, 1.0) else ""))
        if p)
    t0 = float(np.asarray(result.arrays["t"], dtype=float)[0])
    faults, fault_script = _fault_legend(scene, t0)
    return (
        '<div id="mbcdr-legend">'
        + (f"<b>{_escape(title)}</b><br>" if title else "")
        + (f"{_escape(what)}<br>" if what else "")
        + 't = <span id="mbcdr-time">0.00</span> s<br>'
        + (f"{_escape(note)}<br>" if note else "")
        + faults
        + f'cable tension: {lo:g} N <span class="bar"></span> {hi:g} N, '
        + f'<span style="color:{_css(GREY)}">&#9632;</span> slack (&lt; {SLACK_TENSION:g} N)'
        + "".join(f', <span class="sw" style="background:{_css(BROKEN_RGB)}; height: 2px">'
                  f'</span> {_escape(scene.cable_names[j])} broken at {t + t0:.3f} s '
                  '(drawn thin and dark grey: no tension)' for j, t in scene.broken.items())
        + "<br>"
        + 'end-effector path: '
        + f'<span class="sw" style="background:{_css(DESIRED_PATH_RGB)}"></span> '
        + f'desired <span class="sw" style="background:{_css(ACTUAL_PATH_RGB)}"></span> actual'
        + "</div>" + _cable_labels(scene.cable_names) + fault_script)


#: The fault's colour in the legend (the text, once the fault is applied).
_FAULT_CSS = "#c0392b"
_FAULT_SCRIPT = """<script>
(function () {
  var data = @DATA@;
  setInterval(function () {
    if (typeof viewer === "undefined" || !viewer.animator) { return; }
    var t = viewer.animator.time + 1e-9;
    var state = document.getElementById("mbcdr-safety");
    if (state && data.states.length) {
      var now = data.states[0][1];
      for (var i = 0; i < data.states.length && data.states[i][0] <= t; i++) {
        now = data.states[i][1];
      }
      state.textContent = now;
      state.style.color = now === "running" ? "#222" : "@RED@";
    }
    var faults = document.querySelectorAll(".mbcdr-fault");
    for (var j = 0; j < faults.length; j++) {
      var on = t >= parseFloat(faults[j].dataset.t);
      faults[j].style.color = on ? "@RED@" : "#777";
      faults[j].style.fontWeight = on ? "bold" : "normal";
    }
  }, 100);
})();
</script>""".replace("@RED@", _FAULT_CSS)


def _fault_legend(scene: PlaybackScene, t0: float) -> tuple[str, str]:
    """The legend's lines on the faults and the supervisor (HTML), and the script that
    updates them with the playback's time: each fault's line turns red from its time on,
    and the supervisor's state (``arrays["safety_state"]``) changes as it did. Empty for
    a run without faults and supervisor. ``t0`` [s] is the Result's first time (the
    playback's clock starts at 0)."""
    marks = scene.marks
    if marks.empty:
        return "", ""
    html = "".join(f'<span class="mbcdr-fault" data-t="{f.t - t0:.6f}" style="color: #777">'
                   f"fault: {_escape(f.label)}</span><br>" for f in marks.faults)
    trip = "" if marks.trip_s is None else \
        f"trip at {marks.trip_s:.3f} s" + (f" ({_escape(marks.trip_reason)})"
                                           if marks.trip_reason else "")
    if marks.states:
        html += (f'supervisor: <b id="mbcdr-safety">{_escape(marks.states[0][1])}</b>'
                 + (f", {trip}" if trip else "") + "<br>"
                 + "states: " + " &rarr; ".join(f"{_escape(state)} since {since(t)}"
                                                for t, state in marks.states) + "<br>")
    elif trip:
        html += f"supervisor {trip}<br>"
    data = {"states": [[round(t - t0, 6), state] for t, state in marks.states]}
    return html, _FAULT_SCRIPT.replace("@DATA@", json.dumps(data).replace("</", "<\\/"))


#: Each cable's name, drawn beside its winch: an HTML label kept over the drum's
#: projection on the screen (it follows the orbit and the zoom).
_LABEL_STYLE = ("position: absolute; transform: translate(-50%, -150%); padding: 0 3px; "
                "font-size: 11px; color: #222; background: rgba(255, 255, 255, 0.7); "
                "border-radius: 3px; pointer-events: none; white-space: nowrap;")
_LABEL_SCRIPT = """<script>
setInterval(function () {
  if (typeof viewer === "undefined" || !viewer.camera) { return; }
  var pane = document.getElementById("meshcat-pane");
  var w = pane.clientWidth, h = pane.clientHeight;
  var labels = document.querySelectorAll(".mbcdr-cable");
  for (var i = 0; i < labels.length; i++) {
    var obj = viewer.scene_tree.find(["meshcat", "rig", labels[i].dataset.node]).object;
    var p = obj.position.clone();
    obj.getWorldPosition(p);
    p.project(viewer.camera);
    var hidden = p.z > 1;
    labels[i].style.display = hidden ? "none" : "block";
    labels[i].style.left = ((p.x + 1) / 2 * w) + "px";
    labels[i].style.top = ((1 - p.y) / 2 * h) + "px";
  }
}, 50);
</script>"""


def _cable_labels(names: list[str]) -> str:
    """The cables' labels and the script that keeps them beside the winches."""
    return "".join(f'<div class="mbcdr-cable" data-node="winch_{_escape(n)}" '
                   f'style="{_LABEL_STYLE}">{_escape(n)}</div>' for n in names) \
        + _LABEL_SCRIPT


def write_playback_html(result: Result | str | Path, path: str | Path, fps: float = 50.0, *,
                        robot: CableRobot | None = None, loop: bool = True,
                        max_frames: int | None = MAX_FRAMES) -> Path:
    """Write the playback of ``result`` as one self-contained HTML file.

    The page plays the motion at real speed as soon as it loads (looped when ``loop``;
    meshcat's "Animations" panel, top right, has play/pause/reset and a time slider). It
    needs no server and no network. No meshcat server is started to write it.

    Args:
        result: a Result, or the path of a saved one.
        path: the HTML file to write (its folder is created).
        fps: frames per second of the recorded animation (the Result is downsampled).
        robot: the robot the Result was made with (default: from ``meta.urdf`` and
            ``meta.cables``).
        loop: repeat the animation forever (otherwise it plays once, and meshcat then
            resets it to the first frame).
        max_frames: the most frames recorded (about 1 kB each on the shipped leg); a
            longer run is recorded at a lower frame rate, with a warning and a line in
            the legend ("every 225th tick of 1800 s"), still at real speed. ``None`` for
            no limit. The frames are also kept within :data:`ANIMATION_BYTES`
            (:func:`frame_bytes`), so that a long run's page stays within about 12 MB
            on a robot like the leg.

    Returns:
        The path written.
    """
    result = _as_result(result)
    robot = robot_for_result(result) if robot is None else robot
    asked, duration = fps, result.duration

    def cap(limit: int | None) -> float:
        if limit is None or duration * asked + 1 <= limit:
            return asked
        return max(limit - 1, 1) / duration

    fps = cap(max_frames)
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    scene = PlaybackScene(vis, robot, result, fps=fps)
    scene.build()
    budget = ANIMATION_BYTES // frame_bytes(scene.n_links, len(scene.cable_names))
    if max_frames is None or budget < max_frames:
        if scene.frames.n_frames > budget:   # a robot of many links and cables: fewer
            fps = min(fps, cap(budget))
            recorder = SceneRecorder()
            vis = meshcat.Visualizer(window=recorder)
            scene = PlaybackScene(vis, robot, result, fps=fps)
            scene.build()
    note = ""
    if fps < asked:
        ticks = max(1, result.n_samples - 1) / max(1, scene.frames.n_frames - 1)
        note = (f"{scene.frames.n_frames} frames at {fps:.3g} frames/s: every "
                f"{_ordinal(round(ticks))} tick of {duration:g} s")
        warnings.warn(f"{duration:g} s at {asked:g} frames/s is more than "
                      f"{scene.frames.n_frames} frames: the playback is recorded at "
                      f"{fps:.3g} frames/s ({note})", stacklevel=2)
    vis.set_animation(scene.animation(), play=True, repetitions=math.inf if loop else 1)
    recorder.title = f"mbcdr playback: {Path(path).stem}"
    recorder.overlay = _overlay(result, scene, note)
    html = vis.static_html()
    return atomic_write_text(path, html)


def _ordinal(k: int) -> str:
    """1st, 2nd, 3rd, 4th, ..., 11th, 12th, 13th, 21st, ..."""
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def animation_summary(html: str) -> dict[str, Any]:
    """Decode the recorded commands of a page written by :func:`write_playback_html`.

    Returns the command types in order, and for the animation its fps, its options, and
    the number of keys of each track (``{clip_path: {track: n_keys}}``).
    """
    start = html.index("var mbcdrCommands = [") + len("var mbcdrCommands = [")
    body = html[start:html.index("];", start)]
    cmds = [umsgpack.unpackb(base64.b64decode(s.strip().strip('"')))
            for s in body.split(",") if s.strip()]
    out: dict[str, Any] = {"types": [c["type"] for c in cmds], "tracks": {}}
    for c in cmds:
        if c["type"] == "set_animation":
            out["options"] = c["options"]
            for a in c["animations"]:
                out["fps"] = a["clip"]["fps"]
                out["tracks"][a["path"]] = {t["name"]: len(t["keys"]) for t in a["clip"]["tracks"]}
    return out
