r"""Playback of a :class:`~mbcdr_pin.result.Result` in meshcat: static HTML and a live viewer.

The scene is built once (:meth:`PlaybackScene.build`): the leg from the URDF's visual
geometry (Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer` loads it), the frame
that carries the winches, a drum at each anchor :math:`A_j`, a thin cylinder per cable from
:math:`A_j` to its attachment :math:`B_j`, and the desired (``foot_d``) and actual
(``foot``) ankle paths. Afterwards only transforms and properties change: the link poses,
each cable's pose and length (a unit cylinder scaled along its axis), and its colour, which
shows the *actual* tension :math:`T_j` (:func:`tension_colors`): blue at ``t_min``, red at
``t_max``, grey when slack (:math:`T_j <` :data:`SLACK_TENSION`).

* :func:`write_playback_html` records a meshcat :class:`~meshcat.animation.Animation` at
  ``fps`` frames per second of the Result's time (real speed, looped) and writes the file
  returned by meshcat's ``Visualizer.static_html()``: one self-contained HTML page with
  meshcat's viewer inlined, which plays by itself in any browser, with no server and no
  network. No meshcat server is started: the Visualizer talks to a :class:`SceneRecorder`,
  an in-memory stand-in for meshcat's ZMQ window.
* :func:`serve` is ``mbcdr view``: a meshcat server bound to 127.0.0.1 only, and the result
  played in real time, looped, until Ctrl-C. The server (meshcat's ZMQ/websocket bridge)
  runs in a thread of this process, not as meshcat's usual subprocess, whose web server
  would listen on every interface.

Two differences from meshcat's own ``static_html()`` page, on purpose: the commands run in a
fixed order (objects, then properties and transforms, then the animation) and synchronously.
meshcat's page decodes each command with an asynchronous ``fetch`` and puts the animation
first, so a colour track (``.material.color`` of a cable's mesh) can bind before its mesh
exists and then stays dead.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import io
import json
import math
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

try:
    with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated zmq.eventloop.ioloop
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.geometry as mg
        import umsgpack
        from meshcat.animation import Animation, AnimationClip, AnimationTrack
except ImportError as exc:  # pragma: no cover - meshcat is a declared dependency
    raise ImportError("the playback needs meshcat; install it with: pip install meshcat") from exc

from ..exceptions import MbcdrError, ResultError
from ..model import CableRobot
from ..resources import default_cables, package_dirs
from ..result import Result

#: A cable below this tension [N] is drawn slack (grey).
SLACK_TENSION = 1.0
#: Colours (RGB in [0, 1]) of the tension map: t_min, t_max, and slack.
BLUE = (0.10, 0.35, 1.00)
RED = (1.00, 0.10, 0.05)
GREY = (0.62, 0.62, 0.62)
#: Paths: desired (green) and actual (black) ankle trajectories.
DESIRED_PATH_RGB = (0.05, 0.65, 0.25)
ACTUAL_PATH_RGB = (0.08, 0.08, 0.08)
FRAME_RGB = (0.30, 0.31, 0.34)
DRUM_RGB = (0.15, 0.15, 0.17)
BACKGROUND = ((1.0, 1.0, 1.0), (0.80, 0.83, 0.88))  # top, bottom

CABLE_RADIUS = 0.006  # [m], drawn (thicker than a real cable, to be seen)
DRUM_RADIUS = 0.035  # [m]
DRUM_LENGTH = 0.05  # [m]
POST_SIZE = 0.03  # [m], square section of the frame's bars
PATH_WIDTH = 0.006  # [m], width of the ribbons that draw the foot paths
CAMERA_FOV = 35.0  # [deg], vertical field of view
VIEW_ASPECT = 1.25  # width / height the camera framing assumes (1000 x 800)
MAX_FRAMES = 8000  # frames recorded at most in a static playback (about 9 MB)
LOCALHOST = "127.0.0.1"


class ViewerError(MbcdrError):
    """The live viewer cannot start (for example, its port is taken)."""


# --------------------------------------------------------------------------------------
# Pure helpers: colours, frame sampling
# --------------------------------------------------------------------------------------
def tension_colors(T: np.ndarray, t_min: float | np.ndarray, t_max: float | np.ndarray,
                   slack: float = SLACK_TENSION) -> np.ndarray:
    r"""RGB colours (..., 3) in [0, 1] of tensions ``T`` [N].

    Linear from :data:`BLUE` at ``t_min`` to :data:`RED` at ``t_max`` (clamped outside),
    :data:`GREY` where :math:`T <` ``slack``. ``t_min`` and ``t_max`` broadcast against
    ``T`` (one per cable is fine).
    """
    T = np.asarray(T, dtype=float)
    lo = np.asarray(t_min, dtype=float)
    hi = np.asarray(t_max, dtype=float)
    x = np.clip((T - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0)
    blue, red = np.asarray(BLUE), np.asarray(RED)
    rgb = blue + x[..., None] * (red - blue)
    rgb[T < slack] = GREY
    return rgb


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Sample index nearest to each frame time ``t[0] + k / fps`` (real speed).

    ``floor(duration * fps) + 1`` frames: 501 for 10 s at 50 frames/s.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ResultError("the time array 't' is empty")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    if t.size == 1:
        return np.zeros(1, dtype=int)
    times = t[0] + np.arange(n_frames) / fps
    right = np.clip(np.searchsorted(t, times), 1, t.size - 1)
    left = right - 1
    nearest = np.where(np.abs(t[right] - times) < np.abs(times - t[left]), right, left)
    return np.clip(nearest, 0, t.size - 1)


def _per_cable(value: Any, m: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.broadcast_to(arr, (m,)).copy()
    except ValueError as exc:
        raise ResultError(f"meta '{name}' must be a number or one per cable, got {value!r}") \
            from exc


def robot_for_result(result: Result) -> CableRobot:
    """The robot a Result was made with, from its ``meta['urdf']`` and ``meta['cables']``."""
    urdf = result.meta.get("urdf")
    cables = result.meta.get("cables") or default_cables()
    return CableRobot.from_files(urdf, cables)


def _as_result(result: Result | str | Path) -> Result:
    return result if isinstance(result, Result) else Result.load(result)


def _unit_y_quaternions(u: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) turning the y axis onto the unit vectors ``u`` (F, m, 3).

    A cylinder is symmetric, so it may be turned onto -u instead: each cable keeps one
    choice over the whole motion (the one that points mostly to +y, far from the
    half-way quaternion's singularity at -y), so that frames interpolate smoothly.
    """
    flip = np.median(u[..., 1], axis=0) < 0.0  # (m,)
    u = np.where(flip[None, :, None], -u, u)
    q = np.stack([u[..., 2], np.zeros(u.shape[:-1]), -u[..., 0], 1.0 + u[..., 1]], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    half_turn = np.array([1.0, 0.0, 0.0, 0.0])  # u = -y exactly: 180 deg about x
    return np.where(norm > 1e-9, q / np.maximum(norm, 1e-12), half_turn)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _hex(rgb: tuple[float, float, float] | np.ndarray) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgb)
    return (r << 16) + (g << 8) + b


# --------------------------------------------------------------------------------------
# A meshcat "window" that records the scene instead of talking to a server
# --------------------------------------------------------------------------------------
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
                for key in [k for k in store if k == path or k.startswith(prefix)]:
                    del store[key]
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


def _css(rgb: tuple[float, float, float]) -> str:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


_PAGE = _PAGE.replace("{blue}", _css(BLUE)).replace("{red}", _css(RED))


# --------------------------------------------------------------------------------------
# The scene
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlaybackFrames:
    """The Result sampled at the playback frames (F frames, m cables).

    Attributes:
        index: sample index of each frame in the Result.
        t: time of each frame from the start [s].
        theta: joint angles (F, n) [rad].
        attach: attachment points B_j (F, m, 3) [m].
        T: actual tensions (F, m) [N] (NaN when the Result has none).
    """

    index: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    attach: np.ndarray
    T: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.index.size)


class PlaybackScene:
    """The meshcat scene of a Result: leg, winch frame, winches, cables and foot paths.

    Build the geometry once with :meth:`build`; then either record the whole motion with
    :meth:`animation`, or show frame k live with :meth:`show`.

    Args:
        vis: the meshcat Visualizer (a live one, or one on a :class:`SceneRecorder`).
        robot: the robot the Result was made with (its URDF gives the leg's geometry).
        result: the Result.
        fps: frames per second of the playback (the Result is downsampled to it).
    """

    def __init__(self, vis: meshcat.Visualizer, robot: CableRobot, result: Result,
                 fps: float = 50.0) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        self.vis = vis
        self.robot = robot
        self.fps = float(fps)
        arrays, meta = result.arrays, result.meta
        if "theta" not in arrays or "t" not in arrays:
            raise ResultError("the playback needs the arrays 't' and 'theta'")
        theta_all = np.asarray(arrays["theta"], dtype=float)
        if theta_all.ndim != 2 or theta_all.shape[1] != robot.n_dof:
            raise ResultError(f"'theta' has shape {theta_all.shape}, the robot has "
                              f"{robot.n_dof} joints")
        idx = frame_indices(arrays["t"], fps)
        theta = theta_all[idx]
        # The cables as recorded (anchors, attachments, names, bounds): the robot's cable
        # file may have changed since the run; only its URDF (the leg) is needed.
        recorded = "anchors" in meta and "attach" in arrays
        if recorded:
            anchors = np.asarray(meta["anchors"], dtype=float).reshape(-1, 3)
            attach = np.asarray(arrays["attach"], dtype=float)[idx]
        else:
            anchors = robot.anchors.copy()
            attach = (np.asarray(arrays["attach"], dtype=float)[idx] if "attach" in arrays
                      else np.stack([robot.attachment_points(th) for th in theta]))
        m = anchors.shape[0]
        if attach.ndim != 3 or attach.shape[1:] != (m, 3):
            raise ResultError(f"'attach' has shape {attach.shape[1:]} per sample, "
                              f"expected ({m}, 3)")
        T = (np.asarray(arrays["T"], dtype=float)[idx] if "T" in arrays
             else np.full((idx.size, m), np.nan))
        if T.shape != (idx.size, m):
            raise ResultError(f"'T' has {T.shape[1]} cables, expected {m}")
        t = np.asarray(arrays["t"], dtype=float)
        self.frames = PlaybackFrames(index=idx, t=t[idx] - t[0], theta=theta, attach=attach, T=T)
        self.anchors = anchors
        same = m == robot.n_cables
        self.t_min = _per_cable(meta.get("t_min", robot.t_min if same else np.nan), m, "t_min")
        self.t_max = _per_cable(meta.get("t_max", robot.t_max if same else np.nan), m, "t_max")
        finite = T[np.isfinite(T)]
        if np.isnan(self.t_min).any():
            self.t_min[np.isnan(self.t_min)] = float(finite.min()) if finite.size else 0.0
        if np.isnan(self.t_max).any():
            self.t_max[np.isnan(self.t_max)] = float(finite.max()) if finite.size else 1.0
        names = list(meta.get("cable_names") or (robot.cable_names if same else []))
        self.cable_names = names if len(names) == m else [f"cable_{j + 1}" for j in range(m)]
        self.paths = {key: np.asarray(arrays[key], dtype=float) for key in ("foot_d", "foot")
                      if key in arrays}

        # The reduced visual geometry, matching the reduced kinematic model.
        geom = pin.buildGeomFromUrdf(robot.full_model, str(robot.urdf_path),
                                     pin.GeometryType.VISUAL, package_dirs=package_dirs())
        if robot.locked_ids:
            _, geom = pin.buildReducedModel(robot.full_model, geom, robot.locked_ids,
                                            robot.q_ref_full)
        self.model = robot.model
        self.data = robot.model.createData()
        self.geom_model = geom
        self.geom_data = geom.createData()
        self._pin_viz = MeshcatVisualizer(self.model, None, geom, data=self.data,
                                          visual_data=self.geom_data)
        self._leg_paths: list[str] = []
        self._static_leg: dict[str, np.ndarray] = {}
        self._compute_motion()

    # ---------------------------------------------------------------- per-frame state
    def _compute_motion(self) -> None:
        fr = self.frames
        F, m = fr.n_frames, self.anchors.shape[0]
        n_geom = len(self.geom_model.geometryObjects)
        poses = np.zeros((F, n_geom, 7))  # xyz, quaternion (x, y, z, w)
        for k in range(F):
            pin.forwardKinematics(self.model, self.data, fr.theta[k])
            pin.updateGeometryPlacements(self.model, self.data, self.geom_model,
                                         self.geom_data)
            for g, placement in enumerate(self.geom_data.oMg):
                poses[k, g] = pin.SE3ToXYZQUAT(placement)
        self._leg_poses = poses
        # Extent of the leg over the motion: the corners of each geometry's local box.
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g, go in enumerate(self.geom_model.geometryObjects):
            corners = _local_box_corners(go) * np.asarray(go.meshScale, dtype=float)
            for k in range(F):
                M = pin.XYZQUATToSE3(poses[k, g])
                w = corners @ M.rotation.T + M.translation
                lo, hi = np.minimum(lo, w.min(axis=0)), np.maximum(hi, w.max(axis=0))
        self.leg_extent = (lo, hi)
        d = self.anchors[None, :, :] - fr.attach  # B_j -> A_j
        length = np.linalg.norm(d, axis=-1)
        u = d / np.maximum(length, 1e-9)[..., None]
        self._cable_mid = 0.5 * (self.anchors[None, :, :] + fr.attach)
        self._cable_quat = _unit_y_quaternions(u)
        self._cable_len = length
        T = np.where(np.isnan(fr.T), 0.0, fr.T)
        self._cable_rgb = tension_colors(T, self.t_min, self.t_max)
        assert self._cable_rgb.shape == (F, m, 3)

    def _node(self, name: str) -> meshcat.Visualizer:
        return self.vis[name]

    # ---------------------------------------------------------------- geometry, once
    def build(self) -> None:
        """Create every object once, pose it at frame 0, and set the camera and lights."""
        self._build_leg()
        self._build_rig()
        self._build_cables()
        self._build_paths()
        self._set_view()
        self.show(0, colors=True)

    def _build_leg(self) -> None:
        viz = self._pin_viz
        viz.initViewer(viewer=self.vis)
        viz.loadViewerModel(rootNodeName="leg")
        for g, go in enumerate(self.geom_model.geometryObjects):
            name = viz.getViewerNodeName(go, pin.GeometryType.VISUAL)
            scale = np.asarray(go.meshScale, dtype=float)
            if go.parentJoint == 0:  # fixed to the world: one transform, never animated
                T = pin.XYZQUATToSE3(self._leg_poses[0, g]).homogeneous
                T[:3, :3] = T[:3, :3] * scale
                self._static_leg[name] = T
                self._node(name).set_transform(T)
            else:
                self._leg_paths.append(name)
        self._leg_index = {viz.getViewerNodeName(go, pin.GeometryType.VISUAL): g
                           for g, go in enumerate(self.geom_model.geometryObjects)}
        self._leg_scale = {viz.getViewerNodeName(go, pin.GeometryType.VISUAL):
                           np.asarray(go.meshScale, dtype=float)
                           for go in self.geom_model.geometryObjects}

    def _build_rig(self) -> None:
        """The frame that holds the winches: a post per anchor column, a top beam, a drum
        at each anchor (axis along y), behind the leg's plane as seen from the camera."""
        A = self.anchors
        y_leg = float(np.mean(A[:, 1]))
        y_frame = y_leg + 0.5 * DRUM_LENGTH + 0.5 * POST_SIZE  # behind the drums
        z_top = self._frame_top()
        frame_mat = mg.MeshLambertMaterial(color=_hex(FRAME_RGB))
        xs = sorted({round(float(x), 4) for x in A[:, 0]})
        for i, x in enumerate(xs):
            node = self._node(f"rig/post_{i}")
            node.set_object(mg.Box([POST_SIZE, POST_SIZE, z_top + 0.5 * POST_SIZE]),
                            frame_mat)
            node.set_transform(_translation([x, y_frame, 0.5 * (z_top + 0.5 * POST_SIZE)]))
        beam = self._node("rig/beam")
        beam.set_object(mg.Box([xs[-1] - xs[0] + POST_SIZE, POST_SIZE, POST_SIZE]), frame_mat)
        beam.set_transform(_translation([0.5 * (xs[0] + xs[-1]), y_frame, z_top]))
        drum_mat = mg.MeshLambertMaterial(color=_hex(DRUM_RGB))
        for j, name in enumerate(self.cable_names):
            node = self._node(f"rig/winch_{name}")
            node.set_object(mg.Cylinder(DRUM_LENGTH, DRUM_RADIUS), drum_mat)  # along y
            node.set_transform(_translation(A[j] + [0.0, 0.25 * DRUM_LENGTH, 0.0]))

    def _frame_top(self) -> float:
        """Height [m] of the frame's top beam: above every drum and above the leg."""
        top = max(float(self.anchors[:, 2].max()) + DRUM_RADIUS, float(self.leg_extent[1][2]))
        return top + 0.05 + 0.5 * POST_SIZE

    def _build_cables(self) -> None:
        for j, name in enumerate(self.cable_names):
            rgb = self._cable_rgb[0, j]
            self._node(f"cables/{name}").set_object(
                mg.Cylinder(1.0, CABLE_RADIUS), mg.MeshLambertMaterial(color=_hex(rgb)))

    def _build_paths(self) -> None:
        y = float(np.mean(self.anchors[:, 1])) - 0.07  # in front of the foot
        for key, rgb in (("foot_d", DESIRED_PATH_RGB), ("foot", ACTUAL_PATH_RGB)):
            if key not in self.paths:
                continue
            pts = _decimate_path(self.paths[key], 2000)
            geometry = _ribbon(pts[:, [0, 2]], y - (0.002 if key == "foot" else 0.0),
                               PATH_WIDTH)
            if geometry is not None:
                self._node(f"paths/{key}").set_object(
                    geometry, mg.MeshBasicMaterial(color=_hex(rgb), side=2))

    def _set_view(self) -> None:
        """Light background, no axes, and a camera on the right of the leg looking along +y
        (x forward to the right, z up) that frames the leg, the cables and the winches.

        The scene root ``/meshcat`` is translated by minus the scene's centre, because
        meshcat's orbit controls aim at the world origin whatever ``/Cameras/default``'s
        transform is.
        """
        top, bottom = BACKGROUND
        self.vis["/Background"].set_property("top_color", list(top))
        self.vis["/Background"].set_property("bottom_color", list(bottom))
        self.vis["/Axes"].set_property("visible", False)
        centre, distance = self.camera_framing()
        # meshcat's orbit controls always aim at the world origin: move the scene (and the
        # floor grid) so that the middle of the scene sits there.
        self.vis.set_transform(_translation(-centre))
        self.vis["/Grid"].set_transform(_translation(-centre))
        cam = self.vis["/Cameras/default/rotated/<object>"]
        cam.set_property("fov", CAMERA_FOV)
        # In the camera's y-up frame, (0, 0, d) is d along world -y from the target.
        cam.set_property("position", [0.0, 0.0, float(distance)])

    def camera_framing(self) -> tuple[np.ndarray, float]:
        """Target point [m] and distance [m] of a side view that holds the whole scene."""
        pts = [self.anchors - DRUM_RADIUS, self.anchors + DRUM_RADIUS,
               self.frames.attach.reshape(-1, 3), *self.leg_extent]
        pts += [p for p in self.paths.values()]
        P = np.vstack(pts)
        lo, hi = P.min(axis=0), P.max(axis=0)
        lo[0] -= 0.5 * POST_SIZE
        hi[0] += 0.5 * POST_SIZE
        lo[2] = min(lo[2], 0.0)  # the floor
        hi[2] = max(hi[2], self._frame_top() + 0.5 * POST_SIZE)
        centre = 0.5 * (lo + hi)
        centre[1] = float(np.mean(self.anchors[:, 1]))
        half_h = 0.5 * max(hi[2] - lo[2], (hi[0] - lo[0]) / VIEW_ASPECT) * 1.06
        distance = half_h / math.tan(math.radians(0.5 * CAMERA_FOV))
        return centre, distance

    # ---------------------------------------------------------------- live display
    def leg_transform(self, name: str, k: int) -> np.ndarray:
        T = pin.XYZQUATToSE3(self._leg_poses[k, self._leg_index[name]]).homogeneous
        T[:3, :3] = T[:3, :3] * self._leg_scale[name]
        return T

    def cable_transform(self, j: int, k: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = _quat_matrix(self._cable_quat[k, j]) * [1.0, self._cable_len[k, j], 1.0]
        T[:3, 3] = self._cable_mid[k, j]
        return T

    def cable_rgb(self, k: int) -> np.ndarray:
        """Colours (m, 3) of the cables at frame k."""
        return self._cable_rgb[k]

    def show(self, k: int, *, colors: bool | np.ndarray = True) -> None:
        """Pose the scene at frame k (live). ``colors`` may be a mask of cables to recolour."""
        for name in self._leg_paths:
            self._node(name).set_transform(self.leg_transform(name, k))
        mask = np.ones(len(self.cable_names), bool) if colors is True else \
            np.zeros(len(self.cable_names), bool) if colors is False else np.asarray(colors)
        for j, name in enumerate(self.cable_names):
            node = self._node(f"cables/{name}")
            node.set_transform(self.cable_transform(j, k))
            if mask[j]:
                node.set_property("color", [*map(float, self._cable_rgb[k, j]), 1.0])

    # ---------------------------------------------------------------- recorded animation
    def animation(self) -> Animation:
        """A meshcat Animation of the whole motion: one key per frame, at ``fps``."""
        fps = self.fps
        F = self.frames.n_frames
        frames = list(range(F))
        anim = Animation(default_framerate=fps)

        def clip(path: str, tracks: dict[str, tuple[str, np.ndarray]]) -> None:
            node = self._node(path)
            anim.clips[node.path] = AnimationClip(
                tracks={name: AnimationTrack(name, jstype, frames=list(frames),
                                             values=np.round(values, 6).tolist())
                        for name, (jstype, values) in tracks.items()},
                fps=fps)

        for name in self._leg_paths:
            g = self._leg_index[name]
            pose = self._leg_poses[:, g]
            clip(name, {"position": ("vector3", pose[:, :3]),
                        "quaternion": ("quaternion", pose[:, 3:])})
        for j, name in enumerate(self.cable_names):
            scale = np.ones((F, 3))
            scale[:, 1] = self._cable_len[:, j]
            clip(f"cables/{name}", {"position": ("vector3", self._cable_mid[:, j]),
                                    "quaternion": ("quaternion", self._cable_quat[:, j]),
                                    "scale": ("vector3", scale)})
            # the mesh itself carries the material
            clip(f"cables/{name}/<object>",
                 {"material.color": ("color", self._cable_rgb[:, j])})
        return anim


def _translation(p: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(p, dtype=float)
    return T


def _local_box_corners(go: pin.GeometryObject) -> np.ndarray:
    """The 8 corners (8, 3) [m] of a geometry's local bounding box (its origin if unknown)."""
    try:
        shape = go.geometry
        shape.computeLocalAABB()
        lo, hi = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
    except (AttributeError, RuntimeError):
        return np.zeros((1, 3))
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def _decimate_path(P: np.ndarray, max_points: int) -> np.ndarray:
    step = max(1, int(math.ceil(P.shape[0] / max_points)))
    out = P[::step]
    if (P.shape[0] - 1) % step:
        out = np.vstack([out, P[-1:]])
    return out


def _ribbon(xz: np.ndarray, y: float, width: float) -> mg.TriangularMeshGeometry | None:
    """A flat strip of ``width`` [m] along the polyline ``xz`` (N, 2) in the plane y."""
    keep = np.r_[True, np.linalg.norm(np.diff(xz, axis=0), axis=1) > 1e-6]
    xz = xz[keep]
    if xz.shape[0] < 2:
        return None
    tangent = np.gradient(xz, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (0.5 * width)
    left, right = xz + normal, xz - normal
    N = xz.shape[0]
    verts = np.zeros((2 * N, 3))
    verts[0::2, 0], verts[0::2, 2] = left[:, 0], left[:, 1]
    verts[1::2, 0], verts[1::2, 2] = right[:, 0], right[:, 1]
    verts[:, 1] = y
    i = 2 * np.arange(N - 1)
    faces = np.concatenate([np.column_stack([i, i + 1, i + 2]),
                            np.column_stack([i + 1, i + 3, i + 2])])
    return mg.TriangularMeshGeometry(verts, faces)


def _overlay(result: Result, scene: PlaybackScene) -> str:
    meta = result.meta
    lo, hi = float(np.min(scene.t_min)), float(np.max(scene.t_max))
    ctrl = meta.get("controller")
    if isinstance(ctrl, dict):  # the simulator stores the controller's description
        ctrl = ctrl.get("name")
    title = " / ".join(str(v) for v in (ctrl, meta.get("run") or meta.get("scenario")) if v)
    return (
        '<div id="mbcdr-legend">'
        + (f"<b>{_escape(title)}</b><br>" if title else "")
        + 't = <span id="mbcdr-time">0.00</span> s<br>'
        + f'cable tension: {lo:g} N <span class="bar"></span> {hi:g} N, '
        + f'<span style="color:{_css(GREY)}">&#9632;</span> slack (&lt; {SLACK_TENSION:g} N)<br>'
        + f'foot path: <span class="sw" style="background:{_css(DESIRED_PATH_RGB)}"></span> '
        + f'desired <span class="sw" style="background:{_css(ACTUAL_PATH_RGB)}"></span> actual'
        + "</div>")


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


# --------------------------------------------------------------------------------------
# Static export
# --------------------------------------------------------------------------------------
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
        robot: the robot the Result was made with (default: from ``meta['urdf']`` and
            ``meta['cables']``).
        loop: repeat the animation forever (otherwise it plays once, and meshcat then
            resets it to the first frame).
        max_frames: the most frames recorded (about 1 kB each); a longer run is
            recorded at a lower frame rate, with a warning, still at real speed. ``None``
            for no limit.

    Returns:
        The path written.
    """
    result = _as_result(result)
    robot = robot_for_result(result) if robot is None else robot
    if max_frames is not None and result.duration * fps + 1 > max_frames:
        slower = (max_frames - 1) / result.duration
        warnings.warn(f"{result.duration:g} s at {fps:g} frames/s is more than {max_frames} "
                      f"frames: the playback is recorded at {slower:.3g} frames/s",
                      stacklevel=2)
        fps = slower
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    scene = PlaybackScene(vis, robot, result, fps=fps)
    scene.build()
    vis.set_animation(scene.animation(), play=True, repetitions=math.inf if loop else 1)
    recorder.title = f"mbcdr playback: {Path(path).stem}"
    recorder.overlay = _overlay(result, scene)
    html = vis.static_html()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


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


# --------------------------------------------------------------------------------------
# Live viewer
# --------------------------------------------------------------------------------------
def _bridge_class() -> type:
    """meshcat's ZMQ/websocket bridge, bound to 127.0.0.1 only (meshcat's own server
    listens on every interface), keeping only the latest value of each property."""
    from meshcat.servers.tree import find_node
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def __init__(self, **kwargs: Any) -> None:
            self.http_servers: list[Any] = []
            try:
                super().__init__(**kwargs)
            except BaseException:
                sock = getattr(self, "zmq_socket", None)
                if sock is not None:
                    sock.close(linger=0)
                raise

        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def listen_locally(port: int, address: str | None = None, **kw: Any) -> Any:
                server = listen(port, address=LOCALHOST, **kw)
                self.http_servers.append(server)
                return server

            app.listen = listen_locally
            return app

        def handle_zmq(self, frames: list[bytes]) -> None:
            super().handle_zmq(frames)
            if len(frames) == 3 and frames[0] == b"set_property":
                # meshcat appends every set_property to the node; keep the latest per key
                path = [p for p in frames[1].decode("utf-8").split("/") if p]
                node = find_node(self.tree, path)
                seen: set[str] = set()
                kept = []
                for data in reversed(node.properties):
                    key = umsgpack.unpackb(data).get("property", "")
                    if key not in seen:
                        seen.add(key)
                        kept.append(data)
                node.properties = kept[::-1]

    return LocalBridge


class LiveViewer:
    """A meshcat server on 127.0.0.1 in a background thread, and a client to it.

    Use it as a context manager; :meth:`close` stops the server (sockets closed, thread
    joined). ``port`` is the web port; ``None`` takes the first free one from 7000.
    """

    def __init__(self, port: int | None = None) -> None:
        import asyncio

        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.bridge: Any = None

        def run() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                self.bridge = _bridge_class()(host=LOCALHOST, port=port)
            except BaseException as exc:  # noqa: BLE001 - reported to the caller
                self._error = exc
                self._ready.set()
                loop.close()
                return
            self._ready.set()
            try:
                self.bridge.run()
            finally:
                for server in self.bridge.http_servers:
                    server.stop()
                self.bridge.zmq_stream.close()
                self.bridge.zmq_socket.close(linger=0)
                loop.run_until_complete(loop.shutdown_asyncgens())
                loop.close()

        self._thread = threading.Thread(target=run, name="meshcat-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(20.0):
            raise ViewerError("the meshcat server did not start within 20 s")
        if self._error is not None:
            if isinstance(self._error, OSError):
                raise ViewerError(f"cannot listen on {LOCALHOST}:{port}: "
                                  f"{self._error.strerror or self._error}; choose another "
                                  "port, or none to take the next free one") from self._error
            raise ViewerError(f"the meshcat server failed: {self._error}") from self._error
        self.web_url = self.bridge.web_url
        self.zmq_url = self.bridge.zmq_url
        self.port = int(self.bridge.fileserver_port)
        self.vis = _client(self.zmq_url)

    def listening(self) -> list[tuple[str, int]]:
        """The (address, port) of every listening web socket."""
        out = []
        for server in self.bridge.http_servers:
            for sock in server._sockets.values():
                out.append(sock.getsockname()[:2])
        return out

    def close(self) -> None:
        if self.bridge is not None and self._thread.is_alive():
            self.bridge.ioloop.add_callback(self.bridge.ioloop.stop)
            self._thread.join(10.0)
        try:
            self.vis.window.zmq_socket.close(linger=0)
        except AttributeError:
            pass

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _client(zmq_url: str) -> meshcat.Visualizer:
    """A meshcat Visualizer on the server at ``zmq_url`` (its URL printout silenced)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer(zmq_url=zmq_url)


def _frames_forever(n: int, loop: bool) -> Iterator[int]:
    while True:
        yield from range(n)
        if not loop:
            return


def play_live(scene: PlaybackScene, *, loop: bool = True,
              stop: threading.Event | None = None) -> None:
    """Play the scene in real time on its live Visualizer (one pass, or looped)."""
    F = scene.frames.n_frames
    period = 1.0 / scene.fps
    last_rgb = scene.cable_rgb(0).copy()
    start = time.perf_counter()
    for count, k in enumerate(_frames_forever(F, loop)):
        if stop is not None and stop.is_set():
            return
        if k == 0:
            start = time.perf_counter() - count * period
        rgb = scene.cable_rgb(k)
        changed = np.any(np.abs(rgb - last_rgb) > 1.0 / 255.0, axis=1) | (k == 0)
        last_rgb[changed] = rgb[changed]
        scene.show(k, colors=changed)
        delay = start + (count + 1) * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)


def serve(result_path: str | Path, *, port: int | None = None, loop: bool = True,
          robot: CableRobot | None = None) -> None:
    """``mbcdr view``: serve the live meshcat viewer on 127.0.0.1 and play a result.

    Prints the URL, plays the motion in real time (looped when ``loop``, otherwise once
    and then holds the last frame) until Ctrl-C, then stops the server and returns.

    Raises:
        ResultError: the result file is missing or corrupt.
        ViewerError: the port is taken (``port=None`` takes the next free one instead).
    """
    result = Result.load(result_path)
    robot = robot_for_result(result) if robot is None else robot
    with LiveViewer(port) as live:
        scene = PlaybackScene(live.vis, robot, result)
        scene.build()
        print(f"mbcdr view: open {live.web_url} in a browser (Ctrl-C to stop)", flush=True)
        try:
            play_live(scene, loop=loop)
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("mbcdr view: stopped", flush=True)


# --------------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """``python -m mbcdr_pin.viz.playback result.npz out.html`` (or ``--serve``)."""
    p = argparse.ArgumentParser(prog="python -m mbcdr_pin.viz.playback",
                                description=__doc__.splitlines()[0])
    p.add_argument("result", help="a result .npz written by mbcdr run")
    p.add_argument("html", nargs="?", help="the HTML file to write")
    p.add_argument("--fps", type=float, default=50.0)
    p.add_argument("--serve", action="store_true", help="serve the live viewer instead")
    p.add_argument("--port", type=int, default=None)
    args = p.parse_args(argv)
    try:
        if args.serve or args.html is None:
            serve(args.result, port=args.port)
        else:
            t0 = time.perf_counter()
            out = write_playback_html(args.result, args.html, fps=args.fps)
            print(json.dumps({"html": str(out), "seconds": round(time.perf_counter() - t0, 3),
                              "MB": round(out.stat().st_size / 1e6, 3)}))
    except MbcdrError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
