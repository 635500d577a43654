r"""The cable robot: a Pinocchio model of the limb plus the cable geometry.

One kinematics pass (:meth:`CableRobot.update`) fills the cable lengths
:math:`\rho`, the cable Jacobian :math:`J_c = -\partial\rho/\partial\theta`, and, when
asked, the mass matrix M (CRBA) and the nonlinear effects N, all into preallocated
buffers. The plain API (``cable_lengths``, ``cable_jacobian``, ``mass_matrix``, ...)
returns copies and is meant for users and tests; hot loops call ``update``.

Cable geometry (eq. 2): cable j runs from the winch exit point A_j (fixed in the world)
to the attachment point B_j on a link, :math:`\rho_j = \|A_j - B_j(\theta)\|`. With
:math:`u_j = (A_j - B_j)/\rho_j` the unit vector along which the cable pulls the link,
and the joint motion subspace columns :math:`(v_k, \omega_k)` of ``data.J`` (expressed
at the world origin), the virtual work (eqs. 13-17) gives

.. math:: (J_c)_{jk} = u_j \cdot v_k + (B_j \times u_j)\cdot \omega_k

for every joint k that supports the link of cable j (0 otherwise), so that the
generalized force of the tensions is :math:`U = J_c^T T = W T` (eq. 16).

A cable routed through guides on the links (``route:``, docs/routing.md) is a
:class:`~mbcdr_pin.model.cable_kinds.Cable` of more than two points: the same pass adds
its length and its row of J_c as the sums over its segments (eqs. R1, R2), from
Pinocchio's frame Jacobians of its points.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..config import AttachmentSpec, RobotConfig, load_config
from ..exceptions import ConfigError, ModelError
from .cable_kinds import Cable, CablePoint, RoutedCable, kind_for
from .passive import PassiveJoints, build_passive_joints
from .urdf_check import load_urdf_model, validate_urdf
from .winch import WinchModel


@dataclass
class CableState:
    """Buffers filled by one kinematics pass. Arrays are overwritten by the next pass.

    Attributes:
        rho: cable lengths (m,) [m].
        J_c: cable Jacobian (m, n) [m/rad].
        B: attachment points in the world (m, 3) [m] (the first 3m entries of x).
        M: mass matrix (n, n) [kg m^2], a view of ``data.M`` (valid after a pass with
            dynamics: ``computeAllTerms`` fills it whole, symmetric).
        N: nonlinear effects (n,) [N m], a view of ``data.nle`` (same).
    """

    rho: np.ndarray
    J_c: np.ndarray
    B: np.ndarray
    M: np.ndarray
    N: np.ndarray


class LengthBuffers(NamedTuple):
    """The buffers of the lengths pass (:meth:`CableRobot.update_lengths`, eq. 2), for a
    caller that inlines the pass on the robot's own Data: after
    ``pinocchio.framesForwardKinematics(robot.model, robot.data, theta)``, the points are
    gathered into ``x[:-1]``, ``d = Kd x`` is vec(A_j - B_j), and ``rho2 = S (d * d)``.

    Attributes:
        points: (m,) views of the attachment frames' translations in the Data [m].
        x: (3m + 1,) the attachment points B_1..B_m, then 1.
        Kd: (3m, 3m + 1) maps x to vec(A_j - B_j).
        d: (3m,) the buffer of vec(A_j - B_j) [m].
        S: (m, 3m) sums each cable's three squares.
        rho2: (m,) the buffer of the squared lengths [m^2].
    """

    points: list[np.ndarray]
    x: np.ndarray
    Kd: np.ndarray
    d: np.ndarray
    S: np.ndarray
    rho2: np.ndarray



class CableRobot:
    """A multi-body limb driven by m cables from fixed winches.

    Build it with :meth:`from_files` (URDF + ``cables.yaml``) or :meth:`from_config`.

    Attributes:
        config: the validated configuration.
        model: the Pinocchio model of the controlled joints (other joints locked).
        data: its Pinocchio data.
        winch: the winch model (r, rho0, inertia, friction, torque limit).
        anchors: A_j (m, 3) [m].
        home: the posture at which q = 0 [rad].
        cable_joints: (m,) index of the Pinocchio joint that carries each cable's link.
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        file = config.file
        full = load_urdf_model(config.robot)  # urdfdom's own messages folded in
        self.urdf_path = Path(config.robot)
        self.full_model = full

        # Controlled joints theta and locked joints (pinocchio.buildReducedModel).
        controlled = []
        for i, name in enumerate(config.joints):
            if not full.existJointName(name):
                known = [nm for nm in full.names[1:]]
                raise ConfigError(f"unknown joint (the URDF has: {', '.join(known)})",
                                  file=file, key=f"joints[{i}]", value=name)
            jid = full.getJointId(name)
            if full.joints[jid].nq != 1 or full.joints[jid].nv != 1:
                kind = full.joints[jid].shortname().replace("JointModel", "")
                raise ConfigError(f"{config.robot} makes it a {kind} joint: only revolute and "
                                  "prismatic joints (one coordinate, with limits) can be driven",
                                  file=file, key=f"joints[{i}]", value=name)
            controlled.append(jid)
        kinds = tuple("prismatic" if "Prismatic" in full.joints[j].shortname()
                      or full.joints[j].shortname().startswith("JointModelP") else "revolute"
                      for j in controlled)
        q_ref = pin.neutral(full)
        for name, value in config.locked.items():
            if not full.existJointName(name):
                raise ConfigError("unknown joint", file=file, key=f"locked.{name}", value=name)
            jid = full.getJointId(name)
            if full.joints[jid].nq != 1:
                raise ConfigError("only 1-DOF joints can be given a locked angle", file=file,
                                  key=f"locked.{name}", value=value)
            lo = full.lowerPositionLimit[full.joints[jid].idx_q]
            hi = full.upperPositionLimit[full.joints[jid].idx_q]
            if not lo - 1e-12 <= value <= hi + 1e-12:
                raise ConfigError(f"outside the joint's limits [{lo:.6g}, {hi:.6g}]",
                                  file=file, key=f"locked.{name}", value=value)
            q_ref[full.joints[jid].idx_q] = value
        # the URDF's dynamics and joints, checked for the chosen driven joints (errors name
        # the URDF file and its element)
        validate_urdf(config.robot, driven=config.joints, locked=tuple(config.locked))
        self.q_ref_full = q_ref
        self.locked_ids = [j for j in range(1, full.njoints) if j not in controlled]
        model = pin.buildReducedModel(full, self.locked_ids, q_ref) if self.locked_ids \
            else full.copy()
        names = tuple(model.names[1:])
        if names != config.joints:
            raise ConfigError(f"list the joints in kinematic order: {list(names)}", file=file,
                              key="joints", value=list(config.joints))
        model.gravity = pin.Motion(np.asarray(config.gravity, float), np.zeros(3))
        self.model = model
        self.n_dof = model.nv
        self.n_cables = config.n_cables
        self.joint_names = names
        self.cable_names = tuple(c.name for c in config.cables)
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()

        self.joint_kinds = kinds  # "revolute" or "prismatic", per driven joint
        home = np.zeros(self.n_dof) if config.home is None else np.asarray(config.home, float)
        out = np.flatnonzero((home < self.lower - 1e-12) | (home > self.upper + 1e-12))
        if out.size:
            i = int(out[0])
            what = "the default home 0" if config.home is None else "home"
            raise ConfigError(f"{what} puts {names[i]} outside its limits "
                              f"[{self.lower[i]:.6g}, {self.upper[i]:.6g}]", file=file,
                              key="home" if config.home is not None else "joints",
                              value=float(home[i]))
        self.home = home

        # Attachment points become operational frames of the reduced model.
        frame_ids = []
        self.cable_joints = np.zeros(self.n_cables, dtype=int)
        for j, cab in enumerate(config.cables):
            key = f"cables[{j}].attachment"
            fid = self._add_point_frame(model, cab.attachment, f"cable:{cab.name}", key)
            frame_ids.append(fid)
            if model.frames[fid].parentJoint == 0:
                raise ConfigError("no driven joint moves this link: the cable could do no "
                                  "work", file=file, key=f"{key}.link",
                                  value=cab.attachment.link)
            self.cable_joints[j] = model.frames[fid].parentJoint
        self._cable_frames = tuple(frame_ids)
        # the guides of routed cables (docs/routing.md): frames too, after the attachments
        guide_frames = tuple(
            tuple(self._add_point_frame(model, g, f"cable:{cab.name}:guide{k}",
                                        f"cables[{j}].route[{k}]")
                  for k, g in enumerate(cab.route))
            for j, cab in enumerate(config.cables))
        if config.end_effector is not None and not model.existFrame(config.end_effector.frame):
            raise ConfigError(f"unknown frame (frames: {_frame_list(model)})", file=file,
                              key="end_effector.frame", value=config.end_effector.frame)
        self.end_effector = None if config.end_effector is None else config.end_effector.frame

        # Anchors A_j, possibly relative to a frame's origin at the home posture.
        data0 = model.createData()
        pin.framesForwardKinematics(model, data0, home)
        anchors = np.zeros((self.n_cables, 3))
        for j, cab in enumerate(config.cables):
            origin = np.zeros(3)
            if cab.anchor.relative_to is not None:
                ref = cab.anchor.relative_to
                if not model.existFrame(ref):
                    raise ConfigError("unknown frame or joint", file=file,
                                      key=f"cables[{j}].anchor.relative_to", value=ref)
                origin = data0.oMf[model.getFrameId(ref)].translation.copy()
            anchors[j] = origin + cab.anchor.point
        self.anchors = anchors

        # The cables as point sequences (mbcdr_pin.model.cable_kinds): the winch exit, the
        # guides, the attachment. The straight ones are also computed all at once below.
        cables: list[Cable] = []
        for j, cab in enumerate(config.cables):
            keys = [f"cables[{j}].route[{k}]" for k in range(len(cab.route))]
            fids = (*guide_frames[j], frame_ids[j])
            specs = (*cab.route, cab.attachment)
            pts = [CablePoint(0, None, anchors[j].copy(), None, f"cables[{j}].anchor")]
            for fid, spec, k in zip(fids, specs, [*keys, f"cables[{j}].attachment"],
                                    strict=True):
                fr = model.frames[fid]
                pts.append(CablePoint(int(fr.parentJoint), fid,
                                      fr.placement.translation.copy(), spec.link, k))
            cable = kind_for(cab)(cab.name, tuple(pts))
            if isinstance(cable, RoutedCable):
                cable.check(cable.world_points(data0), file)
            cables.append(cable)
        #: the cables (:class:`~mbcdr_pin.model.cable_kinds.Cable`), one per cable
        self.cables: tuple[Cable, ...] = tuple(cables)
        #: the cables through more than two points, computed by their segment sums
        self._general = tuple(j for j, c in enumerate(cables) if c.n_points > 2)

        # Ancestor mask: cable j acts on joint k iff k supports the cable's link.
        self._mask = np.zeros((self.n_cables, self.n_dof))
        for j, jid in enumerate(self.cable_joints):
            for k in model.supports[int(jid)]:
                if k > 0:
                    self._mask[j, model.joints[k].idx_v] = 1.0

        # x = [vec(B); 1] and one constant matrix K with K x = vec of the rows
        # (A_j - B_j, B_j x A_j) for all cables at once (B x A = -[A]x B): one matmul
        # instead of m subtractions and m cross products.
        m = self.n_cables
        K = np.zeros((6 * m, 3 * m + 1))
        for j, a in enumerate(anchors):
            K[6 * j:6 * j + 3, 3 * j:3 * j + 3] = -np.eye(3)
            K[6 * j:6 * j + 3, -1] = a
            K[6 * j + 3:6 * j + 6, 3 * j:3 * j + 3] = -np.array(
                [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        self._K = K
        # the rows of K that give vec(A_j - B_j), and the sum of each cable's 3 squares
        self._Kd = np.ascontiguousarray(K.reshape(m, 6, -1)[:, :3, :].reshape(3 * m, -1))
        self._S = np.kron(np.eye(m), np.ones(3))
        self._iu = np.triu_indices(self.n_dof, 1)
        self._make_workspace()
        self._query: CableRobot | None = None

        rho0 = self.update(home).rho.copy()
        self.winch = WinchModel.from_cables(config.cables, rho0)
        self.t_min = np.array([c.t_min for c in config.cables])
        self.t_max = np.array([c.t_max for c in config.cables])
        self.stiffness = np.array([c.stiffness for c in config.cables])
        self.damping = np.array([c.damping for c in config.cables])
        # the passive joint moments (end stops, joint damping, the leg's elastic moments)
        M0 = pin.crba(model, model.createData(), home)
        M0.T[self._iu] = M0[self._iu]
        #: the passive joint moments the plant applies (:mod:`mbcdr_pin.model.passive`)
        self.passive: PassiveJoints = build_passive_joints(
            config.joints_passive, names, kinds, self.lower, self.upper,
            1.0 / np.diag(np.linalg.inv(M0)), config.roles)

    # ----------------------------------------------------------------------------------
    # Construction
    # ----------------------------------------------------------------------------------
    @classmethod
    def from_files(cls, urdf: str | Path | None, cables: str | Path) -> CableRobot:
        """Load a URDF and a cable layout.

        Args:
            urdf: the URDF; ``None`` uses the YAML file's ``robot:`` entry.
            cables: the ``cables.yaml`` file.
        """
        if urdf is not None and not Path(urdf).is_file():
            raise ConfigError("URDF file not found", file=urdf)
        return cls(load_config(cables, robot=urdf))

    @classmethod
    def from_config(cls, config: RobotConfig) -> CableRobot:
        return cls(config)

    def _add_point_frame(self, model: pin.Model, spec: AttachmentSpec, name: str,
                         key: str) -> int:
        """A point on a link (``{link, point}`` or ``{link, along, offset}``) as an
        operational frame of ``model``; its id."""
        link = spec.link
        if not model.existFrame(link):
            raise ConfigError(f"unknown link or frame ({_frame_names(model)})",
                              file=self.config.file, key=f"{key}.link", value=link)
        fr = model.frames[model.getFrameId(link)]
        if spec.point is not None:
            b_link = np.asarray(spec.point, float)
        else:
            assert spec.along is not None
            b_link = spec.along * self.distal_point(link) + spec.offset
        placement = fr.placement * pin.SE3(np.eye(3), b_link)
        return model.addFrame(pin.Frame(name, fr.parentJoint, model.getFrameId(link),
                                        placement, pin.FrameType.OP_FRAME))

    def _make_workspace(self) -> None:
        """This object's own Pinocchio Data and hot-path buffers (nothing shared)."""
        m, n = self.n_cables, self.n_dof
        self.data = self.model.createData()
        self._x = np.zeros(3 * m + 1)
        self._x[-1] = 1.0
        self._Lraw = np.zeros(6 * m)  # rho_j times the Pluecker coordinates (u_j, B_j x u_j)
        self._D2 = np.zeros((m, 3))
        self._rho2 = np.zeros(m)
        self._scale = np.zeros((m, n))
        self._ones3 = np.ones(3)
        self._d = np.zeros(3 * m)
        # Views into data.oMf[...].translation: Pinocchio updates them in place, so one
        # np.concatenate gathers every attachment point.
        self._B_views = [self.data.oMf[f].translation for f in self._cable_frames]
        self.state = CableState(rho=np.zeros(m), J_c=np.zeros((m, n)),
                                B=self._x[:-1].reshape(m, 3), M=self.data.M,
                                N=self.data.nle)
        # data.J (6 x n, updated in place); eigenpy hands a 1-D view when n = 1
        J = self.data.J
        self._J = J if J.ndim == 2 else J.reshape(6, 1)

    def clone(self) -> CableRobot:
        """The same robot with its own Pinocchio Data and buffers (the model is shared).

        Every role that runs kinematics (the plant, the controller, the reference
        builder, each analysis) works on its own clone, so that no query of one can
        change the state of another.
        """
        other = copy.copy(self)
        other._make_workspace()
        other._query = None
        return other

    def scaled(self, factor: float) -> CableRobot:
        """A copy whose links' masses and inertias are ``factor`` times this robot's.

        For the mass-mismatch scenario: the plant uses the copy, the controller keeps the
        nominal robot. The CoM positions, the cable geometry and the winches are
        unchanged, so M and the gravity torque scale exactly by ``factor``.
        """
        if not (np.isfinite(factor) and factor > 0):
            raise ConfigError("the mass factor must be > 0", key="mass_factor", value=factor)
        other = copy.copy(self)
        other.model = self.model.copy()
        for i in range(1, other.model.njoints):
            Y = other.model.inertias[i]
            other.model.inertias[i] = pin.Inertia(Y.mass * factor, Y.lever.copy(),
                                                  Y.inertia.copy() * factor)
        other._make_workspace()
        other._query = None
        return other

    def with_passive_known(self, known: bool) -> CableRobot:
        """A copy whose controller-side knowledge of the passive moments is ``known``
        (the plant applies them either way): for a controller that does not know them."""
        other = copy.copy(self)
        other.passive = self.passive.known(known)
        other._make_workspace()
        other._query = None
        return other

    def passive_torque(self, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """The passive joint moments the planner and the controllers include (n,) [N m]:
        :attr:`passive`'s τ_passive(θ, θ̇) when the cable file says the controller knows
        them (``joints_passive.known_to_controller``), else zeros."""
        if not self.passive.known_to_controller:
            return np.zeros(self.n_dof)
        return self.passive.torque(theta, dtheta)

    @property
    def joint_jacobians(self) -> np.ndarray:
        """The joint motion columns ``data.J`` (6, n) of this object's hot-path Data, at
        the world origin, updated in place by every kinematics pass (a view, read-only
        by convention): for a role that reads the kinematics :meth:`update` computed."""
        return self._J


    def _q(self) -> CableRobot:
        """The private clone that serves the plain API, so that a query never changes
        :attr:`state` or :attr:`data` of this object's hot path."""
        if self._query is None:
            self._query = self.clone()
        return self._query

    def distal_point(self, link: str) -> np.ndarray:
        """The segment's distal end in the link frame [m]: the origin of its child joint
        in the URDF (driven or locked), or for a terminal link the farthest fixed child
        frame (a tip marker). Read on the full model, so that a locked child
        joint still ends its segment."""
        full = self.full_model
        if not full.existFrame(link):
            raise ModelError(f"unknown link '{link}'")
        fr = full.frames[full.getFrameId(link)]
        jid = fr.parentJoint
        link_inv = fr.placement.inverse()
        children = [k for k in range(1, full.njoints) if full.parents[k] == jid]
        if len(children) == 1:
            return (link_inv * full.jointPlacements[children[0]]).translation.copy()
        best = np.zeros(3)
        for f in full.frames:
            if f.parentJoint == jid and f.type in (pin.FrameType.FIXED_JOINT,
                                                   pin.FrameType.BODY) and f.name != fr.name:
                p = (link_inv * f.placement).translation
                if np.linalg.norm(p) > np.linalg.norm(best):
                    best = p.copy()
        if not np.any(best):
            raise ModelError(f"link '{link}' has no distal joint or frame for 'along'")
        return best

    # ----------------------------------------------------------------------------------
    # Hot path: one kinematics pass
    # ----------------------------------------------------------------------------------
    def update(self, theta: np.ndarray, dtheta: np.ndarray | None = None) -> CableState:
        """One kinematics pass: lengths, J_c, and (if ``dtheta`` is given) M and N.

        With ``dtheta``, ``pinocchio.computeAllTerms`` serves kinematics, Jacobians,
        CRBA (symmetric) and the nonlinear effects in one call; otherwise
        ``computeJointJacobians`` (forward kinematics plus joint Jacobians) suffices.

        Returns the robot's :class:`CableState` buffers (overwritten by the next call).
        Allocates nothing.
        """
        model, data, st = self.model, self.data, self.state
        if dtheta is None:
            pin.computeJointJacobians(model, data, theta)
        else:
            pin.computeAllTerms(model, data, theta, dtheta)  # st.M, st.N are views
        pin.updateFramePlacements(model, data)
        x, rho = self._x, st.rho
        np.concatenate(self._B_views, out=x[:-1])  # attachment points B_j
        L = np.matmul(self._K, x, out=self._Lraw).reshape(-1, 6)  # (A_j - B_j, B_j x A_j)
        D = L[:, :3]
        np.multiply(D, D, out=self._D2)
        np.matmul(self._D2, self._ones3, out=self._rho2)
        np.sqrt(self._rho2, out=rho)  # eq. (2): rho_j = |A_j - B_j|
        np.divide(self._mask, rho[:, None], out=self._scale)
        # eqs. (13)-(17): (J_c)_jk = u_j . v_k + (B_j x u_j) . w_k for the joints k that
        # support cable j's link, with u_j = (A_j - B_j) / rho_j
        np.matmul(L, self._J, out=st.J_c)
        np.multiply(st.J_c, self._scale, out=st.J_c)
        for j in self._general:  # eqs. (R1), (R2): the routed cables' segment sums
            rho[j] = self.cables[j].length_and_row(model, data, st.J_c[j])
        return st

    @property
    def cable_frames(self) -> tuple[int, ...]:
        """The Pinocchio frame id of each cable's attachment (m,)."""
        return self._cable_frames

    @property
    def jacobian_buffer(self) -> np.ndarray:
        """This robot's Data's joint Jacobian buffer ``data.J`` (6, n), updated in place
        by Pinocchio (a 2-D view also when n = 1)."""
        return self._J

    @property
    def length_buffers(self) -> LengthBuffers:
        """This robot's buffers of the lengths pass (:class:`LengthBuffers`)."""
        return LengthBuffers(self._B_views, self._x, self._Kd, self._d, self._S, self._rho2)

    def update_lengths(self, theta: np.ndarray) -> np.ndarray:
        """The cable lengths alone (eq. 2), without J_c: forward kinematics and the
        attachment points. Returns the ``state.rho`` buffer; ``state.J_c`` is left as the
        last :meth:`update` made it. Allocates nothing."""
        pin.framesForwardKinematics(self.model, self.data, theta)
        x = self._x
        np.concatenate(self._B_views, out=x[:-1])
        d = np.matmul(self._Kd, x, out=self._d)          # vec(A_j - B_j)
        np.multiply(d, d, out=d)
        np.matmul(self._S, d, out=self._rho2)
        rho = np.sqrt(self._rho2, out=self.state.rho)
        for j in self._general:  # eq. (R1)
            rho[j] = self.cables[j].length(self.data)
        return rho

    # ----------------------------------------------------------------------------------
    # Plain API (copies). Each query runs on a private clone (:meth:`_q`): it never
    # changes this object's hot-path ``state`` and ``data``.
    # ----------------------------------------------------------------------------------
    def _theta(self, theta: np.ndarray) -> np.ndarray:
        th = np.asarray(theta, dtype=float)
        if th.shape != (self.n_dof,):
            raise ModelError(f"theta must have shape ({self.n_dof},), got {th.shape}")
        return th

    def cable_lengths(self, theta: np.ndarray) -> np.ndarray:
        """rho(theta) (m,) [m], eq. (2)."""
        return self._q().update(self._theta(theta)).rho.copy()

    def cable_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """J_c = -d rho / d theta (m, n) [m/rad], eq. (17); U = J_c^T T (eq. 16)."""
        return self._q().update(self._theta(theta)).J_c.copy()

    def structure_matrix(self, theta: np.ndarray) -> np.ndarray:
        """W = J_c^T (n, m), so that U = W T."""
        return self.cable_jacobian(theta).T.copy()

    def attachment_points(self, theta: np.ndarray) -> np.ndarray:
        """B_j in the world (m, 3) [m]."""
        return self._q().update(self._theta(theta)).B.copy()

    def cable_directions(self, theta: np.ndarray) -> np.ndarray:
        """Unit vectors (m, 3) from each attachment B_j toward the point before it on the
        cable (its anchor A_j for a straight cable, its last guide for a routed one)."""
        q = self._q()
        st = q.update(self._theta(theta))
        out = (self.anchors - st.B) / st.rho[:, None]
        for j in self._general:
            P = self.cables[j].world_points(q.data)
            d = P[-2] - P[-1]
            out[j] = d / np.linalg.norm(d)
        return out

    @property
    def guide_cables(self) -> tuple[int, ...]:
        """The cable of each guide of the routed cables, cable by cable, in the order of
        :meth:`guide_points` (empty without routed cables)."""
        return tuple(j for j, c in enumerate(self.cables) for _ in c.points[1:-1])

    def guide_points(self, theta: np.ndarray) -> np.ndarray:
        """The guides of the routed cables in the world (G, 3) [m], in the order of
        :attr:`guide_cables`."""
        pts = self.cable_points(theta)
        return np.array([p for P in pts for p in P[1:-1]], dtype=float).reshape(-1, 3)

    @property
    def routed(self) -> bool:
        """Whether any cable runs through more than two points (docs/routing.md)."""
        return bool(self._general)

    @property
    def n_points(self) -> tuple[int, ...]:
        """The number of points of each cable (2 for a straight one)."""
        return tuple(c.n_points for c in self.cables)

    def cable_points(self, theta: np.ndarray) -> list[np.ndarray]:
        """Each cable's points in the world, from the winch exit through the guides to
        the attachment: a list of (K_j + 1, 3) arrays [m]."""
        q = self._q()
        pin.framesForwardKinematics(self.model, q.data, self._theta(theta))
        return [c.world_points(q.data) for c in self.cables]

    def mass_matrix(self, theta: np.ndarray) -> np.ndarray:
        """M(theta) (n, n) [kg m^2] by CRBA, symmetric, eq. (12)."""
        th = self._theta(theta)
        M = pin.crba(self.model, self._q().data, th).copy()  # upper triangle only
        M.T[self._iu] = M[self._iu]
        return M

    def nonlinear_effects(self, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """N(theta, dtheta) (n,) [N m]: Coriolis, centrifugal and gravity, eq. (12)."""
        return pin.nonLinearEffects(self.model, self._q().data, self._theta(theta),
                                    self._theta(dtheta)).copy()

    def gravity_torque(self, theta: np.ndarray) -> np.ndarray:
        """The gravity part of N (n,) [N m]."""
        return pin.computeGeneralizedGravity(self.model, self._q().data,
                                             self._theta(theta)).copy()

    def inverse_dynamics(self, theta: np.ndarray, dtheta: np.ndarray,
                         ddtheta: np.ndarray) -> np.ndarray:
        """U = M(theta) ddtheta + N(theta, dtheta) (n,) [N m], eq. (12), by RNEA."""
        return pin.rnea(self.model, self._q().data, self._theta(theta), self._theta(dtheta),
                        self._theta(ddtheta)).copy()

    def forward_dynamics(self, theta: np.ndarray, dtheta: np.ndarray,
                         U: np.ndarray) -> np.ndarray:
        """ddtheta from M ddtheta + N = U (n,) [rad/s^2], by ABA."""
        return pin.aba(self.model, self._q().data, self._theta(theta), self._theta(dtheta),
                       self._theta(U)).copy()

    def cable_rates(self, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """drho/dt = -J_c dtheta (m,) [m/s]."""
        return -self.cable_jacobian(theta) @ self._theta(dtheta)

    def jacobian_derivative_times_velocity(self, theta: np.ndarray,
                                           dtheta: np.ndarray) -> np.ndarray:
        r"""dJ_c/dt dtheta (m,) [m/s^2], so that :math:`\ddot\rho = -J_c\ddot\theta -
        \dot J_c\dot\theta` exactly.

        From :math:`\dot\rho_j = -u_j\cdot\dot B_j`, at zero joint acceleration
        :math:`\ddot\rho_j = -u_j\cdot a_j + (\|\dot B_j\|^2 - \dot\rho_j^2)/\rho_j`,
        where :math:`a_j` is the classical acceleration of B_j at
        :math:`\ddot\theta = 0`; and :math:`\dot J_c\dot\theta = -\ddot\rho_j`.
        """
        return self.jdot_dtheta(self._theta(theta), self._theta(dtheta), self._q().data)

    def jdot_dtheta(self, theta: np.ndarray, dtheta: np.ndarray,
                    data: pin.Data | None = None) -> np.ndarray:
        """:meth:`jacobian_derivative_times_velocity` on ``data`` (default: this object's
        own hot-path data); for a role that owns its clone (the reference builder)."""
        model = self.model
        data = self.data if data is None else data
        pin.forwardKinematics(model, data, theta, dtheta, np.zeros(self.n_dof))
        pin.updateFramePlacements(model, data)
        out = np.zeros(self.n_cables)
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for j, fid in enumerate(self._cable_frames):
            if j in self._general:
                out[j] = self.cables[j].jdot_dtheta(model, data)
                continue
            d = self.anchors[j] - data.oMf[fid].translation
            rho = np.linalg.norm(d)
            u = d / rho
            v = pin.getFrameVelocity(model, data, fid, frame).linear
            a = pin.getFrameClassicalAcceleration(model, data, fid, frame).linear
            drho = -u @ v
            out[j] = -(-u @ a + (v @ v - drho**2) / rho)
        return out

    def frame_position(self, name: str, theta: np.ndarray) -> np.ndarray:
        """World position of a frame (link, joint or cable attachment) [m]."""
        if not self.model.existFrame(name):
            raise ModelError(f"unknown frame '{name}' (frames: {_frame_list(self.model)})")
        data = self._q().data
        pin.framesForwardKinematics(self.model, data, self._theta(theta))
        return data.oMf[self.model.getFrameId(name)].translation.copy()

    def frame_jacobian(self, name: str, theta: np.ndarray) -> np.ndarray:
        """6 x n Jacobian of a frame in LOCAL_WORLD_ALIGNED axes (linear; angular)."""
        if not self.model.existFrame(name):
            raise ModelError(f"unknown frame '{name}' (frames: {_frame_list(self.model)})")
        fid = self.model.getFrameId(name)
        return pin.computeFrameJacobian(self.model, self._q().data, self._theta(theta), fid,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()

    def link_masses(self) -> dict[str, float]:
        """Mass of each moving body of the reduced model [kg]."""
        out = {}
        for i in range(1, self.model.njoints):
            bodies = [f.name for f in self.model.frames
                      if f.type == pin.FrameType.BODY and f.parentJoint == i]
            out[bodies[-1] if bodies else self.model.names[i]] = float(
                self.model.inertias[i].mass)
        return out

    def summary(self) -> str:
        """A human-readable description: joints, limits, masses, cables, home lengths."""
        lines = [f"robot: {self.urdf_path}", f"joints (n = {self.n_dof}):"]
        for i, nm in enumerate(self.joint_names):
            lines.append(f"  {nm:<16s} limits [{np.degrees(self.lower[i]):7.1f}, "
                         f"{np.degrees(self.upper[i]):7.1f}] deg")
        lines.append("links moved by the joints (mass, with rigidly attached links):")
        for nm, mass in self.link_masses().items():
            lines.append(f"  {nm:<16s} {mass:7.3f} kg")
        rho = self.winch.rho0
        lines.append(f"cables (m = {self.n_cables}):")
        for j, cab in enumerate(self.config.cables):
            via = "".join(f" via {g.link}" for g in cab.route)
            lines.append(
                f"  {cab.name:<14s}{via} on {cab.attachment.link:<14s} rho(home) = "
                f"{rho[j]:.4f} m"
                f"  r = {self.winch.r[j] * 1e3:.3f} mm/rad"
                f"  T in [{cab.t_min:g}, {cab.t_max:g}] N  k = {cab.stiffness:g} N/m")
        return "\n".join(lines)


def _frame_list(model: pin.Model, limit: int = 12) -> str:
    names = [f.name for f in model.frames if f.name != "universe"
             and not f.name.startswith("cable:")]
    return ", ".join(names[:limit]) + (", ..." if len(names) > limit else "")


def _frame_names(model: pin.Model) -> str:
    """The names a cable may be attached to, for a message: the URDF's links, then its
    other frames (joints, fixed joints)."""
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    others = [f.name for f in model.frames if f.type in (pin.FrameType.JOINT,
                                                         pin.FrameType.FIXED_JOINT)
              and f.name != "universe"]
    return f"the URDF has the links {', '.join(links)}" + \
        (f"; and the frames {', '.join(others)}" if others else "")
