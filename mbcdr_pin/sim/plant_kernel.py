r"""The plant's compiled hot path: the cables' geometry and laws in one pass (Numba).

:mod:`mbcdr_pin.sim.plant` evaluates, at every step, the cable lengths and rates, the
one-way cable law, the winch law and the generalized force :math:`U = J_c^T T`. Its
reference kernel does that with a dozen numpy calls on m-vectors through
:meth:`~mbcdr_pin.model.robot.CableRobot.update`. :func:`cable_pass` does the same
mathematics in one loop over the cables, without forming :math:`J_c`:

* the spatial velocity of each body, at the world origin, from the joint Jacobian
  columns :math:`S_k = (v_k, \omega_k)` of ``data.J``, down the tree:
  :math:`\mathcal V_i = \mathcal V_{\lambda(i)} + S_i\dot\theta_i`;
* for cable j on body i, :math:`B_j = R_i p_j + t_i` (``data.oMi``), :math:`\rho_j =
  \|A_j - B_j\|` (eq. 2), :math:`u_j = (A_j - B_j)/\rho_j` and the Pluecker line
  :math:`L_j = (u_j, B_j\times u_j)`, so that :math:`(J_c\dot\theta)_j = L_j\cdot
  \mathcal V_i` (eqs. 13-17);
* the plant's one-way law (stretch :math:`\delta_j = \rho_j - \rho_{0j} - r_j q_j`,
  :math:`T_j = \max(0, k_j\delta_j - c_j((J_c\dot\theta)_j + r_j\dot q_j))` while
  :math:`\delta_j > 0`, else 0) and the winch law
  :math:`I_j\ddot q_j = \tau_j - F_{s,j}\tanh(\dot q_j/v_s) - F_{v,j}\dot q_j
  + s\,r_j T_j` (s = +1, the corrected eq. 10; -1 for the printed one);
* a routed cable (``docs/routing.md``) adds, after its first moving point, one segment
  per further point g (its guides, then its attachment, listed in ``gp``/``gi``): the
  segment's length to :math:`\rho_j` (eq. R1), :math:`L_g\cdot(\mathcal V_b -
  \mathcal V_a)` to :math:`(J_c\dot\theta)_j` (eq. R2; nothing when both ends ride on
  one body), and, once the tension is known, the wrench :math:`T_j L_g` to the body b of
  its far end and :math:`-T_j L_g` to the body a of its near end; constant segments
  before the first moving point are folded into the anchor and ``cf``'s ``rho_fixed``;
* the cable wrenches :math:`T_j L_j` summed up the tree,
  :math:`\mathcal F_i = \sum_{j\,\text{on}\,i} T_j L_j + \sum_{c\,\text{child of}\,i}
  \mathcal F_c`, and :math:`U_i = S_i\cdot\mathcal F_i`, which is :math:`(J_c^T T)_i`
  (eq. 16) because cable j acts on exactly the joints that support its body.

:func:`verlet_drift` and :func:`verlet_kick` are the two halves of the plant's velocity
Verlet step, with the reference's operations in the reference's order. The plant calls
them with Pinocchio's ``computeJointJacobians`` and ``aba`` in between.

The kernels need Numba (the optional ``fast`` extra); :func:`compiled` compiles them
once per process (Numba caches the machine code on disk, so later processes only load
it). They agree with the reference kernel to rounding (``tests/test_plant_kernels.py``).
Arguments are packed into few arrays, because Numba's dispatcher pays for every array
argument on every call (:func:`pack_constants` documents the layout).
"""

from __future__ import annotations

import math
import types
import warnings
from typing import Any

import numpy as np

from ..model.chain_kernel import WK_COLUMNS, chain_aba, chain_fk

__all__ = ["BLOB_PARTS", "CF_COLUMNS", "cable_pass", "chain_accel", "chain_advance",
           "chain_hold", "chain_layout", "chain_observe", "chain_tick", "compiled",
           "hold_torque", "numba_status", "pack_constants", "route_tables", "verlet_drift",
           "verlet_kick"]

#: Columns of the per-cable float constants ``cf`` (m, 16).
CF_COLUMNS = ("px", "py", "pz", "ax", "ay", "az", "rho0", "r", "k", "c", "inertia",
              "coulomb", "viscous", "sign", "inv_vs", "rho_fixed")


def route_tables(anchors: np.ndarray, cables: list[list[tuple[int, np.ndarray]]]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The routing tables of :func:`cable_pass` from the winch exits A_j (m, 3) [m] and
    each cable's further points ``[(joint, point in the joint's frame [m]), ...]`` (joint
    0: a fixed point in the world), ending with its attachment.

    Returns ``(first, start, rho_fixed, gp, gi)``: per cable its first moving point
    (m, 4) ``[joint, x, y, z]``; the fixed point it is reached from (m, 3) [m] (the exit,
    or the last fixed guide before it); the length of the fixed segments before that
    (m,) [m] (0 for a straight cable); then the further points ``gp`` (max(G, 1), 3) [m]
    and the integers ``gi = [offsets (m + 1), joints (G)]``: cable j's further points are
    rows ``offsets[j]:offsets[j + 1]`` of ``gp``.
    """
    m = len(cables)
    first = np.zeros((m, 4))
    start = np.array(anchors, dtype=float).reshape(m, 3)
    rho_fixed = np.zeros(m)
    gp_rows: list[np.ndarray] = []
    joints: list[int] = []
    offsets = [0]
    for j, pts in enumerate(cables):
        k = 0
        while pts[k][0] == 0:                     # fixed points: folded into the start
            p = np.asarray(pts[k][1], float)
            rho_fixed[j] += float(np.linalg.norm(start[j] - p))
            start[j] = p
            k += 1
        first[j, 0] = pts[k][0]
        first[j, 1:] = pts[k][1]
        for jid, p in pts[k + 1:]:
            gp_rows.append(np.asarray(p, float))
            joints.append(int(jid))
        offsets.append(len(joints))
    gp = np.array(gp_rows, float).reshape(-1, 3) if gp_rows else np.zeros((1, 3))
    gi = np.array([*offsets, *joints], dtype=np.int64)
    return first, start, rho_fixed, gp, gi


def pack_constants(pts: np.ndarray, anchors: np.ndarray, rho0: np.ndarray, r: np.ndarray,
                   k: np.ndarray, c: np.ndarray, inertia: np.ndarray, coulomb: np.ndarray,
                   viscous: np.ndarray, sign: float, inv_vs: float, out: np.ndarray | None = None,
                   rho_fixed: np.ndarray | None = None) -> np.ndarray:
    """The float constants of :func:`cable_pass`, one row per cable (:data:`CF_COLUMNS`):
    the attachment point p_j in its joint's frame [m], the anchor A_j [m], rho0 [m],
    r [m/rad], k [N/m], c [N s/m], I [kg m^2], F_s [N m], F_v [N m s/rad], the sign of
    R T in the winch law, 1 / v_s [s/rad] and the length of a routed cable's fixed
    segments before its first moving point [m] (:func:`route_tables`; 0 by default).
    Written into ``out`` when given (the plant's compiled step holds that array)."""
    m = len(rho0)
    cf = np.zeros((m, len(CF_COLUMNS))) if out is None else out
    cf[:, 0:3] = pts
    cf[:, 3:6] = anchors
    for col, v in zip(range(6, 13), (rho0, r, k, c, inertia, coulomb, viscous),
                      strict=True):
        cf[:, col] = v
    cf[:, 13] = sign
    cf[:, 14] = inv_vs
    cf[:, 15] = 0.0 if rho_fixed is None else rho_fixed
    return cf


# --------------------------------------------------------------------------------------
# The kernels (plain Python that Numba compiles; they also run, slowly, uncompiled)
# --------------------------------------------------------------------------------------
def cable_pass(P, V, X, J, tau, cf, ci, out, acc, work, pp, gp, gi, sw):
    """One evaluation at positions P = [theta, q] and velocities V = [dtheta, dq].

    Args:
        P, V: (n + m,).
        X: (njoints, 12), the joint placements ``data.oMi``: the rotation by columns,
            then the translation (one strided view of Pinocchio's array).
        J: (6, n), ``data.J`` after ``computeJointJacobians``.
        tau: (m,) the motor torques [N m].
        cf: (m, 16) the float constants (:func:`pack_constants`).
        ci: (2m + n,) int: each cable's joint, each cable's velocity index, and each
            joint's parent velocity index (-1 for the root).
        out: (3m + m + n,) written: B (m, 3) by rows [m], T (m,) [N], U = J_c^T T (n,)
            [N m].
        acc: written from index n on: the winch accelerations ``acc[n + j]``
            [rad/s^2].
        work: (2n, 6) work space (body velocities, then wrenches).
        pp: the passive joint moments, packed (:meth:`~mbcdr_pin.model.passive.
            PassiveJoints.packed`): added to U, so that U = J_c^T T + tau_passive.
        gp, gi: the routed cables' further points and their offsets and joints
            (:func:`route_tables`; ``gi[:m + 1]`` all 0 without routed cables).
        sw: (max(G, 1), 6) work space: each further segment's line L_g.
    """
    n = J.shape[1]
    m = tau.shape[0]
    ot = 3 * m                       # T in out
    ou = 4 * m                       # U in out
    for i in range(n):
        w = V[i]
        p = ci[2 * m + i]
        for a in range(6):
            base = work[p, a] if p >= 0 else 0.0
            work[i, a] = base + J[a, i] * w
            work[n + i, a] = 0.0
    for j in range(m):
        jid = ci[j]
        px = cf[j, 0]
        py = cf[j, 1]
        pz = cf[j, 2]
        bx = X[jid, 0] * px + X[jid, 3] * py + X[jid, 6] * pz + X[jid, 9]
        by = X[jid, 1] * px + X[jid, 4] * py + X[jid, 7] * pz + X[jid, 10]
        bz = X[jid, 2] * px + X[jid, 5] * py + X[jid, 8] * pz + X[jid, 11]
        out[3 * j] = bx
        out[3 * j + 1] = by
        out[3 * j + 2] = bz
        dx = cf[j, 3] - bx
        dy = cf[j, 4] - by
        dz = cf[j, 5] - bz
        rho = math.sqrt(dx * dx + dy * dy + dz * dz)        # eq. (2)
        g0 = gi[j]
        g1 = gi[j + 1]
        if g1 > g0:
            rho = _route_pass(rho, dx, dy, dz, bx, by, bz, jid, j, X, work, gp, gi, sw,
                              out, cf[j, 15], m)           # eqs. (R1), (R2)
        r = cf[j, 7]
        d = rho - cf[j, 6] - r * P[n + j]                  # stretch
        dq = V[n + j]
        t = 0.0
        if d > 0.0:
            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz) if g1 > g0 else 1.0 / rho
            ux = dx * inv
            uy = dy * inv
            uz = dz * inv
            mx = by * uz - bz * uy                          # B x u
            my = bz * ux - bx * uz
            mz = bx * uy - by * ux
            i = ci[m + j]
            jd = (ux * work[i, 0] + uy * work[i, 1] + uz * work[i, 2]
                  + mx * work[i, 3] + my * work[i, 4] + mz * work[i, 5])  # (J_c dth)_j
            if g1 > g0:
                jd += _route_rate(j, jid, work, gi, sw, m)
            t = cf[j, 8] * d - cf[j, 9] * (jd + r * dq)    # k d + c d', d' = -J dth - r dq
            if t > 0.0:                                     # a cable only pulls
                f = n + i
                work[f, 0] += t * ux
                work[f, 1] += t * uy
                work[f, 2] += t * uz
                work[f, 3] += t * mx
                work[f, 4] += t * my
                work[f, 5] += t * mz
                if g1 > g0:
                    _route_wrench(t, j, jid, work, gi, sw, m, n)
            else:
                t = 0.0
        out[ot + j] = t
        # eqs. (10) (sign: mbcdr_pin.sim.plant) and (11) with the smoothed sign
        acc[n + j] = (tau[j] - cf[j, 11] * math.tanh(dq * cf[j, 14]) - cf[j, 12] * dq
                      + cf[j, 13] * r * t) / cf[j, 10]
    for i in range(n - 1, -1, -1):
        f = n + i
        s = 0.0
        for a in range(6):
            s += J[a, i] * work[f, a]
        out[ou + i] = s                                     # eq. (16)
        p = ci[2 * m + i]
        if p >= 0:
            for a in range(6):
                work[n + p, a] += work[f, a]
    # tau_passive (mbcdr_pin.model.passive), added to U: per joint the end stops
    # -s(d/w)(k d + c dth) with s(u) = u^3 (10 - 15u + 6u^2), the joint damping -b dth
    # and the constant; then the terms a exp(c0 + c . theta)
    for i in range(n):
        x = P[i]
        v = V[i]
        k = pp[i, 2]
        c = pp[i, 3]
        w = pp[i, 4]
        t = pp[i, 6] - pp[i, 5] * v
        d = x - pp[i, 1]                                    # beyond the upper stop
        if d > 0.0:
            u = d / w
            s = 1.0 if u >= 1.0 else u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
            t -= s * (k * d + c * v)
        d = pp[i, 0] - x                                    # beyond the lower stop
        if d > 0.0:
            u = d / w
            s = 1.0 if u >= 1.0 else u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
            t += s * (k * d - c * v)
        out[ou + i] += t
    for row in range(n, pp.shape[0]):
        e = pp[row, 2]
        for j in range(n):
            e += pp[row, 3 + j] * P[j]
        out[ou + int(pp[row, 0])] += pp[row, 1] * math.exp(e)


def _route_pass(rho, dx, dy, dz, bx, by, bz, jid, j, X, work, gp, gi, sw, out, rho_fixed,
                m):
    """A routed cable's further segments (:func:`cable_pass`): their lengths added to
    ``rho`` (eq. R1), their lines L_g into ``sw`` (zero for a segment on one body), the
    attachment into ``out``; returns rho."""
    rho += rho_fixed
    ax = bx
    ay = by
    az = bz
    ja = jid
    for g in range(gi[j], gi[j + 1]):
        jb = gi[m + 1 + g]
        px = gp[g, 0]
        py = gp[g, 1]
        pz = gp[g, 2]
        qx = X[jb, 0] * px + X[jb, 3] * py + X[jb, 6] * pz + X[jb, 9]
        qy = X[jb, 1] * px + X[jb, 4] * py + X[jb, 7] * pz + X[jb, 10]
        qz = X[jb, 2] * px + X[jb, 5] * py + X[jb, 8] * pz + X[jb, 11]
        ex = ax - qx                                        # toward the winch
        ey = ay - qy
        ez = az - qz
        s = math.sqrt(ex * ex + ey * ey + ez * ez)
        rho += s
        if jb == ja:
            for a in range(6):
                sw[g, a] = 0.0
        else:
            inv = 1.0 / s
            ux = ex * inv
            uy = ey * inv
            uz = ez * inv
            sw[g, 0] = ux
            sw[g, 1] = uy
            sw[g, 2] = uz
            sw[g, 3] = qy * uz - qz * uy                    # q x u
            sw[g, 4] = qz * ux - qx * uz
            sw[g, 5] = qx * uy - qy * ux
        ax = qx
        ay = qy
        az = qz
        ja = jb
    out[3 * j] = ax
    out[3 * j + 1] = ay
    out[3 * j + 2] = az
    return rho


def _route_rate(j, jid, work, gi, sw, m):
    """The further segments' part of (J_c dtheta)_j: L_g . (V_b - V_a) (eq. R2)."""
    jd = 0.0
    ja = jid
    for g in range(gi[j], gi[j + 1]):
        jb = gi[m + 1 + g]
        if jb != ja:
            if jb > 0:
                i = jb - 1
                for a in range(6):
                    jd += sw[g, a] * work[i, a]
            if ja > 0:
                i = ja - 1
                for a in range(6):
                    jd -= sw[g, a] * work[i, a]
        ja = jb
    return jd


def _route_wrench(t, j, jid, work, gi, sw, m, n):
    """The further segments' wrenches: +T L_g on the far end's body, -T L_g on the near
    end's (eq. R2 transposed)."""
    ja = jid
    for g in range(gi[j], gi[j + 1]):
        jb = gi[m + 1 + g]
        if jb != ja:
            if jb > 0:
                f = n + jb - 1
                for a in range(6):
                    work[f, a] += t * sw[g, a]
            if ja > 0:
                f = n + ja - 1
                for a in range(6):
                    work[f, a] -= t * sw[g, a]
        ja = jb


def verlet_drift(z, acc, h, vp):
    """The first half of a velocity-Verlet step on z = [P, V]: v += h/2 a, x += h v, and
    the predicted velocity vp = v + h/2 a (the reference's operations)."""
    npos = acc.shape[0]
    hh = 0.5 * h
    for i in range(npos):
        half = acc[i] * hh
        v = z[npos + i] + half
        z[npos + i] = v
        z[i] = z[i] + v * h
        vp[i] = v + half


def verlet_kick(z, acc, ddth, h):
    """The second half: a[:n] = ddtheta (a[n:] is already there), v += h/2 a."""
    npos = acc.shape[0]
    hh = 0.5 * h
    for i in range(ddth.shape[0]):
        acc[i] = ddth[i]
    for i in range(npos):
        z[npos + i] = z[npos + i] + acc[i] * hh


def hold_torque(tau, tmax, on, held, acc, inv_inertia, n):
    """:meth:`~mbcdr_pin.sim.plant.Plant.set_torque`: ``held = on * clip(tau, ±tmax)``
    (``on`` is 1.0, or 0.0 for a disabled motor), and the cached winch accelerations
    ``acc[n:]`` follow the change of torque exactly (they are affine in it)."""
    for j in range(held.shape[0]):
        t = tau[j]
        b = tmax[j]
        if t > b:
            t = b
        if t < -b:
            t = -b
        if on[j] == 0.0:
            t = 0.0
        d = t - held[j]
        held[j] = t
        acc[n + j] += d * inv_inertia[j]


def _end_effector(X, eef, ee):
    """The end effector's position from its joint's placement: ``eef = [joint, p (3)]``
    (joint -1: none)."""
    jid = int(eef[0])
    if jid < 0:
        return
    px = eef[1]
    py = eef[2]
    pz = eef[3]
    for r in range(3):
        ee[r] = X[jid, r] * px + X[jid, 3 + r] * py + X[jid, 6 + r] * pz + X[jid, 9 + r]


def chain_accel(P, V, tau, cf, ci, jf, ji, grav, X, J, ko, acc, work, wk, pp, ext, gp, gi, sw):
    """One evaluation with the chain in compiled code (:mod:`mbcdr_pin.model.
    chain_kernel`): the kinematics at P, :func:`cable_pass`, then the joint
    accelerations of eq. (18) under U = J_c^T T + tau_passive + ext, into ``acc[:n]``."""
    n = jf.shape[0]
    m = tau.shape[0]
    chain_fk(P, jf, ji, wk, X, J)
    cable_pass(P, V, X, J, tau, cf, ci, ko, acc, work, pp, gp, gi, sw)
    for i in range(n):
        ko[4 * m + i] += ext[i]
    chain_aba(V, ko[4 * m:], jf, ji, grav, wk, acc)


def chain_advance(z, acc, vp, tau, cf, ci, jf, ji, grav, X, J, ko, work, wk, pp, ext, h, gp,
                  gi, sw):
    """``ext.shape[0]`` velocity-Verlet steps (:meth:`~mbcdr_pin.sim.plant.Plant.step`,
    the same operations in the same order as :func:`verlet_drift`, the evaluation and
    :func:`verlet_kick`), ``ext[s]`` the external joint torque of step s."""
    n = jf.shape[0]
    m = tau.shape[0]
    npos = n + m
    P = z[:npos]
    hh = 0.5 * h
    for s in range(ext.shape[0]):
        for i in range(npos):
            half = acc[i] * hh
            v = z[npos + i] + half
            z[npos + i] = v
            z[i] = z[i] + v * h
            vp[i] = v + half
        chain_fk(P, jf, ji, wk, X, J)
        cable_pass(P, vp, X, J, tau, cf, ci, ko, acc, work, pp, gp, gi, sw)
        for i in range(n):
            ko[4 * m + i] += ext[s, i]
        chain_aba(vp, ko[4 * m:], jf, ji, grav, wk, acc)
        for i in range(npos):
            z[npos + i] = z[npos + i] + acc[i] * hh


def chain_observe(z, tau, cf, ci, jf, ji, X, J, ko, acc, work, wk, pp, eef, ee, fresh, gp, gi,
                  sw):
    """The tensions, attachment points (into ``ko``) and end effector (into ``ee``) at
    the state z; the kinematics are recomputed unless ``fresh``."""
    n = jf.shape[0]
    m = tau.shape[0]
    npos = n + m
    if not fresh:
        chain_fk(z[:npos], jf, ji, wk, X, J)
    cable_pass(z[:npos], z[npos:], X, J, tau, cf, ci, ko, acc, work, pp, gp, gi, sw)
    _end_effector(X, eef, ee)


#: The parts of the compiled chain's one buffer, in order (:func:`chain_layout`).
BLOB_PARTS = ("z", "acc", "vp", "tau", "cf", "jf", "grav", "X", "J", "ko", "work", "wk", "pp",
              "ko_obs", "acc_obs", "eef", "ee", "tmax", "on", "inv_I", "gp", "sw")


def chain_layout(n: int, m: int, pp_shape: tuple[int, int], g: int = 1
                 ) -> dict[str, tuple[int, tuple]]:
    """Where each part of :data:`BLOB_PARTS` lies in the compiled chain's float buffer:
    ``name -> (offset, shape)``; ``g``: the rows of the routing table ``gp``
    (:func:`route_tables`). One buffer (and one of integers) because Numba's
    dispatcher pays for every array argument of every call."""
    shapes = {"z": (2 * (n + m),), "acc": (n + m,), "vp": (n + m,), "tau": (m,),
              "cf": (m, len(CF_COLUMNS)), "jf": (n, 51), "grav": (3,), "X": (n + 1, 12),
              "J": (6, n), "ko": (4 * m + n,), "work": (2 * n, 6), "wk": (n, WK_COLUMNS),
              "pp": tuple(pp_shape), "ko_obs": (4 * m + n,), "acc_obs": (n + m,),
              "eef": (4,), "ee": (3,), "tmax": (m,), "on": (m,), "inv_I": (m,),
              "gp": (g, 3), "sw": (g, 6)}
    out, o = {}, 0
    for name in BLOB_PARTS:
        shape = shapes[name]
        out[name] = (o, shape)
        o += int(np.prod(shape))
    return out


def chain_hold(F, I, tau):
    """:func:`hold_torque` on the parts of the buffer F that I locates (:func:`chain_tick`):
    the torque limits, the motors' flags and the winches' inverse inertias are there."""
    n = I[0]
    m = I[1]
    o = I[4:4 + 20]
    hold_torque(tau, F[o[17]:o[17] + m], F[o[18]:o[18] + m], F[o[3]:o[3] + m],
                F[o[1]:o[1] + n + m], F[o[19]:o[19] + m], n)


def chain_tick(F, I, ext, h, observe, fresh):
    """``ext.shape[0]`` plant steps (:func:`chain_advance`), then, with ``observe``, the
    observation (:func:`chain_observe`), on the parts of the buffer F that the integers
    I locate: ``I = [n, m, pp rows, pp columns, the offsets of BLOB_PARTS, ci, ji, gi]``
    (``gi``: :func:`route_tables`)."""
    n = I[0]
    m = I[1]
    o = I[4:4 + 22]
    npos = n + m
    z = F[o[0]:o[0] + 2 * npos]
    acc = F[o[1]:o[1] + npos]
    vp = F[o[2]:o[2] + npos]
    tau = F[o[3]:o[3] + m]
    cf = F[o[4]:o[4] + m * 16].reshape((m, 16))
    jf = F[o[5]:o[5] + n * 51].reshape((n, 51))
    grav = F[o[6]:o[6] + 3]
    X = F[o[7]:o[7] + (n + 1) * 12].reshape((n + 1, 12))
    J = F[o[8]:o[8] + 6 * n].reshape((6, n))
    ko = F[o[9]:o[9] + 4 * m + n]
    work = F[o[10]:o[10] + 12 * n].reshape((2 * n, 6))
    wk = F[o[11]:o[11] + n * WK_COLUMNS].reshape((n, WK_COLUMNS))
    pp = F[o[12]:o[12] + I[2] * I[3]].reshape((I[2], I[3]))
    ko_obs = F[o[13]:o[13] + 4 * m + n]
    acc_obs = F[o[14]:o[14] + npos]
    eef = F[o[15]:o[15] + 4]
    ee = F[o[16]:o[16] + 3]
    b = 4 + 22
    ci = I[b:b + 2 * m + n]
    ji = I[b + 2 * m + n:b + 2 * m + 3 * n].reshape((n, 2))
    b2 = b + 2 * m + 3 * n
    gi = I[b2:b2 + m + 1 + I[b2 + m]]
    g = o[21] - o[20]
    gp = F[o[20]:o[20] + g].reshape((g // 3, 3))
    sw = F[o[21]:o[21] + 2 * g].reshape((g // 3, 6))
    if ext.shape[0] > 0:
        chain_advance(z, acc, vp, tau, cf, ci, jf, ji, grav, X, J, ko, work, wk, pp, ext, h,
                      gp, gi, sw)
        fresh = True
    if observe:
        chain_observe(z, tau, cf, ci, jf, ji, X, J, ko_obs, acc_obs, work, wk, pp, eef, ee,
                      fresh, gp, gi, sw)


# --------------------------------------------------------------------------------------
# Compilation
# --------------------------------------------------------------------------------------
_KERNELS = {"_route_pass": _route_pass, "_route_rate": _route_rate,
            "_route_wrench": _route_wrench}
#: the kernels that call the ones above
_KERNELS1 = {"cable_pass": cable_pass, "verlet_drift": verlet_drift,
            "verlet_kick": verlet_kick, "hold_torque": hold_torque, "chain_fk": chain_fk,
            "chain_aba": chain_aba, "_end_effector": _end_effector}
#: the kernels that call the ones above (compiled against their compiled forms)
_FUSED = {"chain_accel": chain_accel, "chain_advance": chain_advance,
          "chain_observe": chain_observe}
_FUSED2 = {"chain_tick": chain_tick, "chain_hold": chain_hold}
_COMPILED: dict[str, Any] | None = None
_STATUS = "not tried"


def compiled() -> dict[str, Any] | None:
    """The kernels compiled by Numba, by name, or ``None`` when Numba is not installed
    or cannot compile them (:func:`numba_status` says why). Compiled once per process."""
    global _COMPILED, _STATUS
    if _COMPILED is not None or _STATUS != "not tried":
        return _COMPILED
    try:
        import numba
    except ImportError:
        _STATUS = 'Numba cannot be imported (it is a dependency: pip install numba)'
        return None
    try:
        out = _compile(numba, cache=True)
    except Exception:  # noqa: BLE001 - e.g. no writable cache: compile in memory
        try:
            out = _compile(numba, cache=False)
        except Exception as exc:  # noqa: BLE001
            _STATUS = f"Numba could not compile the plant's kernels: {exc}"[:300]
            warnings.warn(f"{_STATUS}; the plant uses its reference kernel", stacklevel=2)
            return None
    _COMPILED = out
    _STATUS = f"Numba {numba.__version__}"
    return _COMPILED


def _compile(numba: Any, *, cache: bool) -> dict[str, Any]:
    out = {name: numba.njit(cache=cache, nogil=True)(f) for name, f in _KERNELS.items()}
    # a fused kernel is a copy of its function whose globals name the compiled kernels;
    # its own module's globals first (chain_fk and chain_aba read model.chain_kernel's
    # offsets)
    for name, f in _KERNELS1.items():
        scope = {**f.__globals__, **out}
        g = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
        g.__module__, g.__qualname__, g.__doc__ = f.__module__, f.__qualname__, f.__doc__
        out[name] = numba.njit(cache=cache, nogil=True)(g)
    scope = {**globals(), **out}
    for name, f in _FUSED.items():
        g = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
        g.__module__, g.__qualname__, g.__doc__ = f.__module__, f.__qualname__, f.__doc__
        out[name] = numba.njit(cache=cache, nogil=True)(g)
    scope = {**globals(), **out}
    for name, f in _FUSED2.items():
        g = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
        g.__module__, g.__qualname__, g.__doc__ = f.__module__, f.__qualname__, f.__doc__
        out[name] = numba.njit(cache=cache, nogil=True)(g)
    _warm_up(out)
    return out


def _warm_up(k: dict[str, Any]) -> None:
    """Compile for the argument types the plant passes, and check that the kernels run
    (a two-cable pendulum-like chain: the result is checked in the plant's tests)."""
    n, m = 1, 2
    z, acc, vp = np.zeros(2 * (n + m)), np.zeros(n + m), np.zeros(n + m)
    k["verlet_drift"](z, acc, 1e-3, vp)
    ddth = np.zeros(4)[:n]
    k["verlet_kick"](z, acc, ddth, 1e-3)
    k["verlet_kick"](z, acc, np.zeros(n), 1e-3)
    base = np.zeros((2, 12))
    X = np.lib.stride_tricks.as_strided(base, (2, 12), base.strides, writeable=False)
    J = np.asfortranarray(np.zeros((6, 2)))[:, :n]
    ci = np.array([1, 1, 0, 0, -1], dtype=np.int64)
    cf = pack_constants(np.zeros((m, 3)), np.ones((m, 3)), np.ones(m), np.ones(m),
                        np.ones(m), np.ones(m), np.ones(m), np.ones(m), np.ones(m), 1.0, 10.0)
    out = np.zeros(4 * m + n)
    pp = np.zeros((n + 1, 8))
    pp[:n, 4] = 1.0
    # the second cable routed over a second point of the same body
    gp, gi, sw = np.ones((1, 3)), np.array([0, 0, 1, 1], dtype=np.int64), np.zeros((1, 6))
    k["cable_pass"](z[:n + m], z[n + m:], X, J, np.zeros(m), cf, ci, out, acc,
                    np.zeros((2 * n, 6)), pp, gp, gi, sw)
    k["hold_torque"](np.zeros(m), np.ones(m), np.ones(m), np.zeros(m), acc, np.ones(m), n)
    # a one-joint revolute chain about z, unit inertia
    jf = np.zeros((n, 51))
    jf[0, 2] = 1.0
    jf[0, 3:12] = np.eye(3).reshape(9)
    jf[0, 15:51] = np.eye(6).reshape(36)
    ji = np.zeros((n, 2), dtype=np.int64)
    ji[0, 0] = -1
    grav = np.array([0.0, 0.0, -9.81])
    Xc = np.zeros((n + 1, 12))
    Jc = np.asfortranarray(np.zeros((6, n)))
    wk = np.zeros((n, WK_COLUMNS))
    work = np.zeros((2 * n, 6))
    k["chain_accel"](z[:n + m], z[n + m:], np.zeros(m), cf, ci, jf, ji, grav, Xc, Jc, out,
                     acc, work, wk, pp, np.zeros(n), gp, gi, sw)
    k["chain_advance"](z, acc, vp, np.zeros(m), cf, ci, jf, ji, grav, Xc, Jc, out, work, wk,
                       pp, np.zeros((2, n)), 1e-3, gp, gi, sw)
    k["chain_observe"](z, np.zeros(m), cf, ci, jf, ji, Xc, Jc, out, acc, work, wk, pp,
                       np.array([-1.0, 0.0, 0.0, 0.0]), np.zeros(3), False, gp, gi, sw)
    lay = chain_layout(n, m, pp.shape)
    F = np.zeros(sum(int(np.prod(sh)) for _, sh in lay.values()))
    for name, value in (("cf", cf), ("jf", jf), ("grav", grav), ("pp", pp),
                        ("eef", np.array([-1.0, 0.0, 0.0, 0.0])), ("gp", gp)):
        o, sh = lay[name]
        F[o:o + value.size] = value.reshape(-1)
    I = np.concatenate([[n, m, *pp.shape], [o for o, _ in lay.values()], ci, ji.reshape(-1),
                        gi]).astype(np.int64)
    k["chain_tick"](F, I, np.zeros((1, n)), 1e-3, True, False)
    k["chain_hold"](F, I, np.zeros(m))


def numba_status() -> str:
    """Why :func:`compiled` returned what it did (``"not tried"`` before the first call)."""
    return _STATUS
