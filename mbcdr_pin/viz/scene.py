r"""The meshcat scene of a :class:`~mbcdr_pin.sim.result.Result`: built once, then posed.

The scene is built once (:meth:`PlaybackScene.build`): the links from the URDF's visual
geometry (Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer` loads it), the frame
that carries the winches, a drum at each anchor :math:`A_j`, a thin cylinder per cable from
:math:`A_j` to its attachment :math:`B_j`, and the desired (``ee_d``) and actual (``ee``)
end-effector paths when the cable file sets ``end_effector``; a routed cable
(``docs/routing.md``) is a polyline of such cylinders, from :math:`A_j` through its guides
(the result's ``guides``) to :math:`B_j`, all in its tension's colour. Afterwards only transforms
and properties change: the link poses, each cable's pose and length (a unit cylinder
scaled along its axis), and its colour, which shows the *actual* tension :math:`T_j`
(:func:`tension_colors`): blue at ``t_min``, red at ``t_max``, grey when slack. A cable
that broke (fault ``cable-break``, :mod:`~mbcdr_pin.viz.fault_marks`) is drawn from the
frame it broke on thin (:data:`BROKEN_WIDTH` of its radius) and dark grey
(:data:`BROKEN_RGB`): it carries no tension. meshcat draws no dashed meshes, hence thin.

The scene is drawn in a *display frame*: the world turned so that up (against gravity)
is +z and the plane of motion faces the camera, so that a y-up model stands as a z-up
one does (:func:`display_rotation`).

:mod:`~mbcdr_pin.viz.static_html` records it into one HTML file;
:mod:`~mbcdr_pin.viz.live` serves it live.
"""

from __future__ import annotations

import math
import warnings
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
        from meshcat.animation import Animation, AnimationClip, AnimationTrack
except ImportError as exc:  # pragma: no cover - meshcat is a declared dependency
    raise ImportError("the playback needs meshcat; install it with: pip install meshcat") from exc

from ..config.resources import default_cables, package_dirs
from ..exceptions import ConfigError, ResultError
from ..model.robot import CableRobot
from ..sim.result import SLACK_TENSION, Result
from .fault_marks import fault_marks

#: Colours (RGB in [0, 1]) of the tension map: t_min, t_max, and slack.
BLUE = (0.10, 0.35, 1.00)
RED = (1.00, 0.10, 0.05)
GREY = (0.62, 0.62, 0.62)
#: A broken cable: dark grey, and this fraction of the cable's radius (thin).
BROKEN_RGB = (0.30, 0.30, 0.30)
BROKEN_WIDTH = 0.35
#: Paths: desired (green) and actual (black) end-effector trajectories.
DESIRED_PATH_RGB = (0.05, 0.65, 0.25)
ACTUAL_PATH_RGB = (0.08, 0.08, 0.08)
FRAME_RGB = (0.30, 0.31, 0.34)
DRUM_RGB = (0.15, 0.15, 0.17)
BACKGROUND = ((1.0, 1.0, 1.0), (0.80, 0.83, 0.88))  # top, bottom

CABLE_RADIUS = 0.006  # [m], drawn (thicker than a real cable, to be seen)
DRUM_RADIUS = 0.035  # [m]
DRUM_LENGTH = 0.05  # [m]
POST_SIZE = 0.03  # [m], square section of the frame's bars
PATH_WIDTH = 0.006  # [m], width of the ribbons that draw the end-effector paths
PATH_POINTS = 2000  # points of a path's ribbon at most
CAMERA_FOV = 35.0  # [deg], vertical field of view
VIEW_ASPECT = 1.25  # width / height the camera framing assumes (1000 x 800)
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
    """The robot a Result was made with, from its ``meta.urdf`` and ``meta.cables``."""
    urdf = result.meta.urdf
    cables = result.meta.cables or default_cables()
    if not isinstance(urdf, (str, type(None))) or not isinstance(cables, (str, Path)):
        raise ResultError("its metadata names no URDF and cable file")
    return CableRobot.from_files(urdf, cables)


def require_meshes(robot: CableRobot) -> None:
    """Refuse a robot whose URDF names a mesh file that cannot be found: the scene draws
    the links from the meshes (without this, coal fails deep inside Pinocchio).

    Raises:
        ConfigError: naming the URDF and the first missing mesh file.
    """
    from ..model.urdf_check import missing_meshes

    missing = missing_meshes(robot.urdf_path, package_dirs())
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise ConfigError(f"mesh file {missing[0]} is missing{more}: the playback cannot "
                          "draw the robot; fix the mesh path in the URDF",
                          file=robot.urdf_path)


def _as_result(result: Result | str | Path) -> Result:
    return result if isinstance(result, Result) else Result.load(result)


def display_rotation(robot: CableRobot, points: np.ndarray) -> np.ndarray:
    """The rotation R (3, 3) from the world to the display frame: up (against gravity, or
    the world z without gravity) becomes +z, and the world axis across which ``points``
    (anchors and attachments) spread least, the normal of the plane of motion, becomes y,
    signed so that the remaining axis keeps its direction (identity for a z-up model
    that moves in the x-z plane)."""
    g = np.asarray(robot.model.gravity.linear, float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
    spread = np.ptp(np.asarray(points, float), axis=0) if len(points) else np.ones(3)
    order = [int(i) for i in np.argsort(spread) if abs(up[int(i)]) < 0.9]
    side = np.eye(3)[order[0] if order else int(np.argmin(np.abs(up)))]
    side = side - (side @ up) * up
    side /= np.linalg.norm(side)
    x = np.cross(side, up)
    rest = np.eye(3)[int(np.argmax(np.abs(x)))]
    if x @ rest < 0.0:
        side, x = -side, -x
    return np.vstack([x, side, up])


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


def _css(rgb: tuple[float, float, float]) -> str:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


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
        guides: the routed cables' guides (F, G, 3) [m] (G = 0 without them).
        guide_cables: the cable of each guide (G,).
    """

    index: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    attach: np.ndarray
    T: np.ndarray
    guides: np.ndarray | None = None
    guide_cables: tuple[int, ...] = ()

    @property
    def n_frames(self) -> int:
        return int(self.index.size)


class PlaybackScene:
    """The meshcat scene of a Result: links, winch frame, winches, cables and the
    end-effector paths.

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

        require_meshes(robot)
        self.vis = vis
        self.robot = robot
        self.fps = float(fps)
        arrays, meta = result.arrays, result.meta
        if "theta" not in arrays or "t" not in arrays:
            raise ResultError("the playback needs the arrays 't' and 'theta'")
        shape = result.shape("theta")
        if len(shape) != 2 or shape[1] != robot.n_dof:
            raise ResultError(f"'theta' has shape {shape}, the robot has "
                              f"{robot.n_dof} joints")
        t = np.asarray(arrays["t"], dtype=float)
        idx = frame_indices(t, fps)
        # only the frames' rows are read (a long run's file is not loaded whole)
        theta = np.asarray(result.take("theta", idx), dtype=float)
        # The cables as recorded (anchors, attachments, names, bounds): the robot's cable
        # file may have changed since the run; only its URDF (the leg) is needed.
        recorded = meta.anchors is not None and "attach" in arrays
        if recorded:
            anchors = np.asarray(meta.anchors, dtype=float).reshape(-1, 3)
            attach = np.asarray(result.take("attach", idx), dtype=float)
        else:
            anchors = robot.anchors.copy()
            attach = (np.asarray(result.take("attach", idx), dtype=float) if "attach" in arrays
                      else np.stack([robot.attachment_points(th) for th in theta]))
        m = anchors.shape[0]
        if attach.ndim != 3 or attach.shape[1:] != (m, 3):
            raise ResultError(f"'attach' has shape {attach.shape[1:]} per sample, "
                              f"expected ({m}, 3)")
        # the routed cables' guides: as recorded, or from the robot for a Result without
        # its cables' record
        guide_cables: tuple[int, ...] = ()
        guides = np.zeros((idx.size, 0, 3))
        if recorded and meta.guide_cables and "guides" in arrays:
            guide_cables = tuple(int(j) for j in meta.guide_cables)
            guides = np.asarray(result.take("guides", idx), dtype=float)
        elif not recorded and robot.routed and m == robot.n_cables:
            guide_cables = robot.guide_cables
            guides = np.stack([robot.guide_points(th) for th in theta])
        if guides.shape[1:] != (len(guide_cables), 3) or \
                any(not 0 <= j < m for j in guide_cables):
            raise ResultError(f"'guides' has shape {guides.shape[1:]} per sample for "
                              f"{len(guide_cables)} guides of {m} cables")
        T = (np.asarray(result.take("T", idx), dtype=float) if "T" in arrays
             else np.full((idx.size, m), np.nan))
        if T.shape != (idx.size, m):
            raise ResultError(f"'T' has {T.shape[1]} cables, expected {m}")
        # everything is drawn in the display frame (module docs)
        Rd = display_rotation(robot, np.vstack([anchors, attach.reshape(-1, 3)]))
        self.display = pin.SE3(Rd, np.zeros(3))
        anchors = anchors @ Rd.T
        attach = attach @ Rd.T
        guides = guides @ Rd.T
        self.frames = PlaybackFrames(index=idx, t=t[idx] - t[0], theta=theta, attach=attach, T=T,
                                     guides=guides, guide_cables=guide_cables)
        self.anchors = anchors
        same = m == robot.n_cables
        self.t_min = _per_cable(meta.t_min if meta.t_min is not None else
                                robot.t_min if same else np.nan, m, "t_min")
        self.t_max = _per_cable(meta.t_max if meta.t_max is not None else
                                robot.t_max if same else np.nan, m, "t_max")
        finite = T[np.isfinite(T)]
        if np.isnan(self.t_min).any():
            self.t_min[np.isnan(self.t_min)] = float(finite.min()) if finite.size else 0.0
        if np.isnan(self.t_max).any():
            self.t_max[np.isnan(self.t_max)] = float(finite.max()) if finite.size else 1.0
        names = list(meta.cable_names or (robot.cable_names if same else []))
        self.cable_names = names if len(names) == m else [f"cable_{j + 1}" for j in range(m)]
        # the paths at the points their ribbons draw (PATH_POINTS at most)
        keep = _path_indices(t.size, PATH_POINTS)
        self.paths = {}
        for key in ("ee_d", "ee"):
            if key in arrays:
                P = np.asarray(result.take(key, keep), dtype=float)
                if np.all(np.isfinite(P)):
                    self.paths[key] = P @ Rd.T
        #: the faults and the supervisor's record (empty for a run without them)
        self.marks = fault_marks(result)
        #: each broken cable's index and the playback time it broke [s] (from the start)
        self.broken: dict[int, float] = {}
        for f in self.marks.faults:
            if f.kind != "cable-break":
                continue
            j = self.cable_names.index(f.cable) if f.cable in self.cable_names \
                else f.cable_index
            if j is not None and 0 <= j < m:
                self.broken.setdefault(j, f.t - float(t[0]))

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
                poses[k, g] = pin.SE3ToXYZQUAT(self.display * placement)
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
        # each cable's first segment, from A_j (to B_j, or to its first guide), and the
        # routed cables' further segments (docs/routing.md)
        first = fr.attach.copy()
        starts, ends, owner = [], [], []
        G = fr.guides if fr.guides is not None else np.zeros((F, 0, 3))
        for j in range(m):
            mine = [g for g, c in enumerate(fr.guide_cables) if c == j]
            if not mine:
                continue
            first[:, j] = G[:, mine[0]]
            chain = [G[:, g] for g in mine] + [fr.attach[:, j]]
            for a, b in zip(chain[:-1], chain[1:]):
                starts.append(a)
                ends.append(b)
                owner.append(j)
        d = self.anchors[None, :, :] - first  # B_j -> A_j
        length = np.linalg.norm(d, axis=-1)
        u = d / np.maximum(length, 1e-9)[..., None]
        self._cable_mid = 0.5 * (self.anchors[None, :, :] + first)
        self._cable_quat = _unit_y_quaternions(u)
        self._cable_len = length
        #: the further segments' cable, and their mid points, quaternions and lengths
        #: (F, S): the nodes ``cables/<name>~<k>``, k = 1, 2, ... along the cable
        self._seg_owner = np.array(owner, dtype=int)
        S0 = np.stack(starts, axis=1) if starts else np.zeros((F, 0, 3))
        S1 = np.stack(ends, axis=1) if ends else np.zeros((F, 0, 3))
        ds = S0 - S1
        self._seg_len = np.linalg.norm(ds, axis=-1)
        self._seg_mid = 0.5 * (S0 + S1)
        self._seg_quat = _unit_y_quaternions(ds / np.maximum(self._seg_len, 1e-9)[..., None])
        self._seg_names = []
        for s, j in enumerate(owner):
            k = 1 + sum(1 for o in owner[:s] if o == j)
            self._seg_names.append(f"{self.cable_names[j]}~{k}")
        T = np.where(np.isnan(fr.T), 0.0, fr.T)
        self._cable_rgb = tension_colors(T, self.t_min, self.t_max)
        assert self._cable_rgb.shape == (F, m, 3)
        self._cable_width = np.ones((F, m))  # of CABLE_RADIUS
        for j, t_break in self.broken.items():
            after = fr.t >= t_break - 1e-9
            self._cable_rgb[after, j] = BROKEN_RGB
            self._cable_width[after, j] = BROKEN_WIDTH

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
        for s, name in enumerate(self._seg_names):
            rgb = self._cable_rgb[0, self._seg_owner[s]]
            self._node(f"cables/{name}").set_object(
                mg.Cylinder(1.0, CABLE_RADIUS), mg.MeshLambertMaterial(color=_hex(rgb)))

    def _build_paths(self) -> None:
        y = float(np.mean(self.anchors[:, 1])) - 0.07  # in front of the chain
        for key, rgb in (("ee_d", DESIRED_PATH_RGB), ("ee", ACTUAL_PATH_RGB)):
            if key not in self.paths:
                continue
            pts = self.paths[key]                 # decimated when read
            geometry = _ribbon(pts[:, [0, 2]], y - (0.002 if key == "ee" else 0.0),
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
        if self.frames.guides is not None and self.frames.guides.size:
            pts.append(self.frames.guides.reshape(-1, 3))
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
        w = self._cable_width[k, j]
        T[:3, :3] = _quat_matrix(self._cable_quat[k, j]) * [w, self._cable_len[k, j], w]
        T[:3, 3] = self._cable_mid[k, j]
        return T

    def segment_transform(self, s: int, k: int) -> np.ndarray:
        """The transform of further segment s of a routed cable at frame k."""
        T = np.eye(4)
        w = self._cable_width[k, self._seg_owner[s]]
        T[:3, :3] = _quat_matrix(self._seg_quat[k, s]) * [w, self._seg_len[k, s], w]
        T[:3, 3] = self._seg_mid[k, s]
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
        for s, name in enumerate(self._seg_names):
            j = int(self._seg_owner[s])
            node = self._node(f"cables/{name}")
            node.set_transform(self.segment_transform(s, k))
            if mask[j]:
                node.set_property("color", [*map(float, self._cable_rgb[k, j]), 1.0])

    @property
    def n_links(self) -> int:
        """The link geometries the animation moves (after :meth:`build`)."""
        return len(self._leg_paths)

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
            scale = np.repeat(self._cable_width[:, j, None], 3, axis=1)
            scale[:, 1] = self._cable_len[:, j]
            clip(f"cables/{name}", {"position": ("vector3", self._cable_mid[:, j]),
                                    "quaternion": ("quaternion", self._cable_quat[:, j]),
                                    "scale": ("vector3", scale)})
            # the mesh itself carries the material
            clip(f"cables/{name}/<object>",
                 {"material.color": ("color", self._cable_rgb[:, j])})
        for s, name in enumerate(self._seg_names):
            j = int(self._seg_owner[s])
            scale = np.repeat(self._cable_width[:, j, None], 3, axis=1)
            scale[:, 1] = self._seg_len[:, s]
            clip(f"cables/{name}", {"position": ("vector3", self._seg_mid[:, s]),
                                    "quaternion": ("quaternion", self._seg_quat[:, s]),
                                    "scale": ("vector3", scale)})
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


def _path_indices(K: int, max_points: int) -> np.ndarray:
    """The samples a path of K points is drawn with: every step-th, at most
    ``max_points`` of them, and the last."""
    step = max(1, int(math.ceil(K / max_points)))
    idx = np.arange(0, K, step)
    return np.r_[idx, K - 1] if K and (K - 1) % step else idx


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
