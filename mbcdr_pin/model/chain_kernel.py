r"""A serial chain's kinematics and articulated-body dynamics in plain loops (for Numba).

The plant's compiled step (:mod:`mbcdr_pin.sim.plant_kernel`) runs every plant step of
a control tick in one call; Pinocchio's ``computeJointJacobians`` and ``aba`` cannot be
called from compiled code, so this module holds the same two computations for the
chains the project builds: 1-DOF revolute or prismatic joints about any axis, in
kinematic order (joint i's velocity index is i − 1), each with its parent's placement
and its link's inertia as Pinocchio holds them (locked joints already merged).

* :func:`chain_fk`: the joint placements :math:`{}^0M_i = {}^0M_{\lambda(i)}\,
  {}^{\lambda(i)}M_i(q_i)` (:math:`{}^{\lambda(i)}M_i = M_{place,i}\,M_J(q_i)`) and the
  joint motion columns at the world origin, :math:`S_i^0 = {}^0X_i S_i`, the layout of
  Pinocchio's ``data.oMi`` and ``data.J``;
* :func:`chain_aba`: Featherstone's articulated-body algorithm in the links' frames
  (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, table 7.1), spatial vectors
  ordered (linear, angular) as Pinocchio orders them, gravity as the base's
  acceleration :math:`a_0 = -g`.

They agree with Pinocchio to rounding (``tests/test_plant_kernels.py``).
:func:`pack_chain` reads the constants from a Pinocchio model, or says why the chain is
not one of these.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["JF_COLUMNS", "WK_COLUMNS", "chain_aba", "chain_fk", "pack_chain"]

#: Columns of the per-joint float constants ``jf`` (n, JF_COLUMNS): the axis (3), the
#: placement in the parent (rotation by rows, 9; translation, 3), the link's spatial
#: inertia at the joint's origin (6 x 6 by rows, 36).
JF_COLUMNS = 51
#: Columns of the per-joint work space ``wk`` (module code).
WK_COLUMNS = 170

# work-space offsets: the placement in the parent (rotation by rows, translation), in
# the world, the velocity, the bias acceleration, the articulated inertia, its bias
# force, U = I^A S, D, u, the acceleration, then scratch: the momentum, the transform to
# the parent (6 x 6) and a product (6 x 6)
_LR, _LP, _OR, _OP, _V, _C, _IA, _PA, _U, _D, _UU, _A, _H, _XM, _MM = \
    0, 9, 12, 21, 24, 30, 36, 72, 78, 84, 85, 86, 92, 98, 134


def pack_chain(model) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """The constants of :func:`chain_fk` and :func:`chain_aba` for a Pinocchio model:
    ``(jf (n, JF_COLUMNS) float, ji (n, 2) int [parent's velocity index or -1, kind
    0 revolute / 1 prismatic], gravity (3,))``, or the reason why the model is not such a
    chain."""
    import pinocchio as pin

    n = model.njoints - 1
    if n < 1 or model.nq != n or model.nv != n:
        return "the chain's joints are not 1-DOF joints"
    data = model.createData()
    q0 = pin.neutral(model)
    jf = np.zeros((n, JF_COLUMNS))
    ji = np.zeros((n, 2), dtype=np.int64)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        if jm.nq != 1 or jm.nv != 1 or jm.idx_v != i - 1 or jm.idx_q != i - 1:
            return "the chain's joints are not 1-DOF joints in kinematic order"
        J = np.asarray(pin.computeJointJacobian(model, data, q0, i)).reshape(6, -1)[:, jm.idx_v]
        lin, ang = J[:3], J[3:]
        if np.linalg.norm(ang) > 0.5 and np.linalg.norm(lin) < 1e-12:
            kind, axis = 0, ang
        elif np.linalg.norm(lin) > 0.5 and np.linalg.norm(ang) < 1e-12:
            kind, axis = 1, lin
        else:
            return f"joint {model.names[i]} is neither revolute nor prismatic"
        if abs(np.linalg.norm(axis) - 1.0) > 1e-12:
            return f"joint {model.names[i]}'s axis is not a unit vector"
        # the joint's motion must be the rotation about (or the translation along) that
        # axis: checked at two angles against Pinocchio's own placement
        for qi in (0.3, -1.1):
            q = q0.copy()
            q[i - 1] = qi
            pin.forwardKinematics(model, data, q)
            M = model.jointPlacements[i] * _joint_motion(kind, axis, qi)
            Mp = data.oMi[model.parents[i]].inverse() * data.oMi[i]
            if not (np.allclose(M.rotation, Mp.rotation, atol=1e-12)
                    and np.allclose(M.translation, Mp.translation, atol=1e-12)):
                return f"joint {model.names[i]}'s motion is not a plain rotation or slide"
        ji[i - 1, 0] = model.parents[i] - 1
        ji[i - 1, 1] = kind
        jf[i - 1, 0:3] = axis
        pl = model.jointPlacements[i]
        jf[i - 1, 3:12] = np.asarray(pl.rotation).reshape(9)
        jf[i - 1, 12:15] = pl.translation
        jf[i - 1, 15:51] = np.asarray(model.inertias[i].matrix()).reshape(36)
    return jf, ji, np.asarray(model.gravity.linear, dtype=float).copy()


def _joint_motion(kind: int, axis: np.ndarray, q: float):
    import pinocchio as pin

    if kind == 0:
        return pin.SE3(pin.AngleAxis(q, axis).matrix(), np.zeros(3))
    return pin.SE3(np.eye(3), axis * q)


# --------------------------------------------------------------------------------------
# The kernels (plain Python that Numba compiles; they also run, slowly, uncompiled)
# --------------------------------------------------------------------------------------
def chain_fk(Q, jf, ji, wk, X, J):
    """The placements and motion columns at the joint positions Q[:n].

    Args:
        Q: (>= n,) positions (the first n are the joints').
        jf, ji: :func:`pack_chain`'s constants.
        wk: (n, WK_COLUMNS) work space: written, the placements in the parent and in the
            world (read by :func:`chain_aba`).
        X: (n + 1, 12) written from row 1: each joint's world placement, the rotation by
            columns then the translation (row 0, the universe, is left as it is).
        J: (6, n) written: the joint motion columns at the world origin (``data.J``).
    """
    n = jf.shape[0]
    for i in range(n):
        q = Q[i]
        ax = jf[i, 0]
        ay = jf[i, 1]
        az = jf[i, 2]
        # the joint's own motion: a rotation about the axis (Rodrigues) or a slide
        if ji[i, 1] == 0:
            c = math.cos(q)
            s = math.sin(q)
            t = 1.0 - c
            r00 = t * ax * ax + c
            r01 = t * ax * ay - s * az
            r02 = t * ax * az + s * ay
            r10 = t * ax * ay + s * az
            r11 = t * ay * ay + c
            r12 = t * ay * az - s * ax
            r20 = t * ax * az - s * ay
            r21 = t * ay * az + s * ax
            r22 = t * az * az + c
            tx = 0.0
            ty = 0.0
            tz = 0.0
        else:
            r00 = 1.0
            r01 = 0.0
            r02 = 0.0
            r10 = 0.0
            r11 = 1.0
            r12 = 0.0
            r20 = 0.0
            r21 = 0.0
            r22 = 1.0
            tx = ax * q
            ty = ay * q
            tz = az * q
        # the placement in the parent: M_place M_J
        for r in range(3):
            p0 = jf[i, 3 + 3 * r]
            p1 = jf[i, 4 + 3 * r]
            p2 = jf[i, 5 + 3 * r]
            wk[i, _LR + 3 * r] = p0 * r00 + p1 * r10 + p2 * r20
            wk[i, _LR + 3 * r + 1] = p0 * r01 + p1 * r11 + p2 * r21
            wk[i, _LR + 3 * r + 2] = p0 * r02 + p1 * r12 + p2 * r22
            wk[i, _LP + r] = jf[i, 12 + r] + p0 * tx + p1 * ty + p2 * tz
        p = ji[i, 0]
        if p < 0:
            for e in range(12):
                wk[i, _OR + e] = wk[i, _LR + e]
        else:
            for r in range(3):
                for cc in range(3):
                    wk[i, _OR + 3 * r + cc] = (wk[p, _OR + 3 * r] * wk[i, _LR + cc]
                                               + wk[p, _OR + 3 * r + 1] * wk[i, _LR + 3 + cc]
                                               + wk[p, _OR + 3 * r + 2] * wk[i, _LR + 6 + cc])
                wk[i, _OP + r] = (wk[p, _OR + 3 * r] * wk[i, _LP]
                                  + wk[p, _OR + 3 * r + 1] * wk[i, _LP + 1]
                                  + wk[p, _OR + 3 * r + 2] * wk[i, _LP + 2] + wk[p, _OP + r])
        for r in range(3):
            for cc in range(3):
                X[i + 1, 3 * cc + r] = wk[i, _OR + 3 * r + cc]
            X[i + 1, 9 + r] = wk[i, _OP + r]
        # the motion column at the world origin: (p x w, w) for a rotation, (v, 0) for a
        # slide, with w (or v) the axis in the world
        wx = wk[i, _OR] * ax + wk[i, _OR + 1] * ay + wk[i, _OR + 2] * az
        wy = wk[i, _OR + 3] * ax + wk[i, _OR + 4] * ay + wk[i, _OR + 5] * az
        wz = wk[i, _OR + 6] * ax + wk[i, _OR + 7] * ay + wk[i, _OR + 8] * az
        if ji[i, 1] == 0:
            px = wk[i, _OP]
            py = wk[i, _OP + 1]
            pz = wk[i, _OP + 2]
            J[0, i] = py * wz - pz * wy
            J[1, i] = pz * wx - px * wz
            J[2, i] = px * wy - py * wx
            J[3, i] = wx
            J[4, i] = wy
            J[5, i] = wz
        else:
            J[0, i] = wx
            J[1, i] = wy
            J[2, i] = wz
            J[3, i] = 0.0
            J[4, i] = 0.0
            J[5, i] = 0.0


def chain_aba(V, tau, jf, ji, grav, wk, out):
    r"""The joint accelerations :math:`\ddot q = ABA(q, \dot q, \tau)` (module docs), at
    the positions of the last :func:`chain_fk` on ``wk``.

    Args:
        V: (>= n,) velocities (the first n are the joints').
        tau: (n,) joint forces [N m or N].
        jf, ji, grav: :func:`pack_chain`'s constants.
        wk: the work space :func:`chain_fk` filled.
        out: (>= n,) written: the accelerations in its first n entries.
    """
    n = jf.shape[0]
    # 1. velocities, bias accelerations, the links' inertias and bias forces
    for i in range(n):
        p = ji[i, 0]
        rev = ji[i, 1] == 0
        ax = jf[i, 0]
        ay = jf[i, 1]
        az = jf[i, 2]
        qd = V[i]
        if p < 0:
            vl0 = 0.0
            vl1 = 0.0
            vl2 = 0.0
            va0 = 0.0
            va1 = 0.0
            va2 = 0.0
        else:
            # the parent's velocity, expressed in this link: R^T (v - t x w), R^T w
            pl0 = wk[p, _V]
            pl1 = wk[p, _V + 1]
            pl2 = wk[p, _V + 2]
            pa0 = wk[p, _V + 3]
            pa1 = wk[p, _V + 4]
            pa2 = wk[p, _V + 5]
            t0 = wk[i, _LP]
            t1 = wk[i, _LP + 1]
            t2 = wk[i, _LP + 2]
            d0 = pl0 - (t1 * pa2 - t2 * pa1)
            d1 = pl1 - (t2 * pa0 - t0 * pa2)
            d2 = pl2 - (t0 * pa1 - t1 * pa0)
            vl0 = wk[i, _LR] * d0 + wk[i, _LR + 3] * d1 + wk[i, _LR + 6] * d2
            vl1 = wk[i, _LR + 1] * d0 + wk[i, _LR + 4] * d1 + wk[i, _LR + 7] * d2
            vl2 = wk[i, _LR + 2] * d0 + wk[i, _LR + 5] * d1 + wk[i, _LR + 8] * d2
            va0 = wk[i, _LR] * pa0 + wk[i, _LR + 3] * pa1 + wk[i, _LR + 6] * pa2
            va1 = wk[i, _LR + 1] * pa0 + wk[i, _LR + 4] * pa1 + wk[i, _LR + 7] * pa2
            va2 = wk[i, _LR + 2] * pa0 + wk[i, _LR + 5] * pa1 + wk[i, _LR + 8] * pa2
        # the joint's velocity S qd, and c = v x (S qd)
        if rev:
            jl0 = 0.0
            jl1 = 0.0
            jl2 = 0.0
            ja0 = ax * qd
            ja1 = ay * qd
            ja2 = az * qd
        else:
            jl0 = ax * qd
            jl1 = ay * qd
            jl2 = az * qd
            ja0 = 0.0
            ja1 = 0.0
            ja2 = 0.0
        wk[i, _C] = (va1 * jl2 - va2 * jl1) + (vl1 * ja2 - vl2 * ja1)
        wk[i, _C + 1] = (va2 * jl0 - va0 * jl2) + (vl2 * ja0 - vl0 * ja2)
        wk[i, _C + 2] = (va0 * jl1 - va1 * jl0) + (vl0 * ja1 - vl1 * ja0)
        wk[i, _C + 3] = va1 * ja2 - va2 * ja1
        wk[i, _C + 4] = va2 * ja0 - va0 * ja2
        wk[i, _C + 5] = va0 * ja1 - va1 * ja0
        vl0 += jl0
        vl1 += jl1
        vl2 += jl2
        va0 += ja0
        va1 += ja1
        va2 += ja2
        wk[i, _V] = vl0
        wk[i, _V + 1] = vl1
        wk[i, _V + 2] = vl2
        wk[i, _V + 3] = va0
        wk[i, _V + 4] = va1
        wk[i, _V + 5] = va2
        for e in range(36):
            wk[i, _IA + e] = jf[i, 15 + e]
        # h = I v; the bias force v x* h = (w x h_lin, w x h_ang + v_lin x h_lin)
        for r in range(6):
            b = 15 + 6 * r
            wk[i, _H + r] = (jf[i, b] * vl0 + jf[i, b + 1] * vl1 + jf[i, b + 2] * vl2
                             + jf[i, b + 3] * va0 + jf[i, b + 4] * va1 + jf[i, b + 5] * va2)
        h0 = wk[i, _H]
        h1 = wk[i, _H + 1]
        h2 = wk[i, _H + 2]
        h3 = wk[i, _H + 3]
        h4 = wk[i, _H + 4]
        h5 = wk[i, _H + 5]
        wk[i, _PA] = va1 * h2 - va2 * h1
        wk[i, _PA + 1] = va2 * h0 - va0 * h2
        wk[i, _PA + 2] = va0 * h1 - va1 * h0
        wk[i, _PA + 3] = (va1 * h5 - va2 * h4) + (vl1 * h2 - vl2 * h1)
        wk[i, _PA + 4] = (va2 * h3 - va0 * h5) + (vl2 * h0 - vl0 * h2)
        wk[i, _PA + 5] = (va0 * h4 - va1 * h3) + (vl0 * h1 - vl1 * h0)
    # 2. the articulated inertias, from the tip to the root
    for i in range(n - 1, -1, -1):
        off = 3 if ji[i, 1] == 0 else 0            # S's non-zero half
        ax = jf[i, 0]
        ay = jf[i, 1]
        az = jf[i, 2]
        for r in range(6):
            b = _IA + 6 * r + off
            wk[i, _U + r] = wk[i, b] * ax + wk[i, b + 1] * ay + wk[i, b + 2] * az
        D = wk[i, _U + off] * ax + wk[i, _U + off + 1] * ay + wk[i, _U + off + 2] * az
        u = tau[i] - (wk[i, _PA + off] * ax + wk[i, _PA + off + 1] * ay
                      + wk[i, _PA + off + 2] * az)
        wk[i, _D] = D
        wk[i, _UU] = u
        p = ji[i, 0]
        if p < 0:
            continue
        inv_d = 1.0 / D
        # Ia = I^A - U U^T / D, pa = p^A + Ia c + U u / D (in place in wk)
        for r in range(6):
            ur = wk[i, _U + r] * inv_d
            for cc in range(6):
                wk[i, _IA + 6 * r + cc] -= ur * wk[i, _U + cc]
        for r in range(6):
            s = wk[i, _PA + r] + wk[i, _U + r] * (u * inv_d)
            for cc in range(6):
                s += wk[i, _IA + 6 * r + cc] * wk[i, _C + cc]
            wk[i, _PA + r] = s
        # to the parent: I_p += X^T Ia X, p_p += X^T pa, X = the motion transform from
        # the parent to this link [[R^T, -R^T [t]x], [0, R^T]]
        for r in range(3):
            for cc in range(3):
                R_t = wk[i, _LR + 3 * cc + r]               # (R^T)[r, cc]
                wk[i, _XM + 6 * (r) + cc] = R_t
                wk[i, _XM + 6 * (r + 3) + cc + 3] = R_t
                wk[i, _XM + 6 * (r + 3) + cc] = 0.0
        t0 = wk[i, _LP]
        t1 = wk[i, _LP + 1]
        t2 = wk[i, _LP + 2]
        for r in range(3):
            # -(R^T [t]x)[r, :] = -(R^T)[r, :] [t]x
            a0 = wk[i, _XM + 6 * (r) + 0]
            a1 = wk[i, _XM + 6 * (r) + 1]
            a2 = wk[i, _XM + 6 * (r) + 2]
            wk[i, _XM + 6 * (r) + 3] = -(a1 * t2 - a2 * t1)
            wk[i, _XM + 6 * (r) + 4] = -(a2 * t0 - a0 * t2)
            wk[i, _XM + 6 * (r) + 5] = -(a0 * t1 - a1 * t0)
        for r in range(6):
            for cc in range(6):
                s = 0.0
                for e in range(6):
                    s += wk[i, _IA + 6 * r + e] * wk[i, _XM + 6 * (e) + cc]
                wk[i, _MM + 6 * (r) + cc] = s
        for r in range(6):
            for cc in range(6):
                s = 0.0
                for e in range(6):
                    s += wk[i, _XM + 6 * (e) + r] * wk[i, _MM + 6 * (e) + cc]
                wk[p, _IA + 6 * r + cc] += s
            s = 0.0
            for e in range(6):
                s += wk[i, _XM + 6 * (e) + r] * wk[i, _PA + e]
            wk[p, _PA + r] += s
    # 3. the accelerations, from the root to the tip (a_0 = -g)
    for i in range(n):
        p = ji[i, 0]
        if p < 0:
            pl0 = -grav[0]
            pl1 = -grav[1]
            pl2 = -grav[2]
            pa0 = 0.0
            pa1 = 0.0
            pa2 = 0.0
        else:
            pl0 = wk[p, _A]
            pl1 = wk[p, _A + 1]
            pl2 = wk[p, _A + 2]
            pa0 = wk[p, _A + 3]
            pa1 = wk[p, _A + 4]
            pa2 = wk[p, _A + 5]
        t0 = wk[i, _LP]
        t1 = wk[i, _LP + 1]
        t2 = wk[i, _LP + 2]
        d0 = pl0 - (t1 * pa2 - t2 * pa1)
        d1 = pl1 - (t2 * pa0 - t0 * pa2)
        d2 = pl2 - (t0 * pa1 - t1 * pa0)
        a_0 = wk[i, _LR] * d0 + wk[i, _LR + 3] * d1 + wk[i, _LR + 6] * d2 + wk[i, _C]
        a_1 = wk[i, _LR + 1] * d0 + wk[i, _LR + 4] * d1 + wk[i, _LR + 7] * d2 + wk[i, _C + 1]
        a_2 = wk[i, _LR + 2] * d0 + wk[i, _LR + 5] * d1 + wk[i, _LR + 8] * d2 + wk[i, _C + 2]
        a_3 = wk[i, _LR] * pa0 + wk[i, _LR + 3] * pa1 + wk[i, _LR + 6] * pa2 + wk[i, _C + 3]
        a_4 = wk[i, _LR + 1] * pa0 + wk[i, _LR + 4] * pa1 + wk[i, _LR + 7] * pa2 + wk[i, _C + 4]
        a_5 = wk[i, _LR + 2] * pa0 + wk[i, _LR + 5] * pa1 + wk[i, _LR + 8] * pa2 + wk[i, _C + 5]
        qdd = (wk[i, _UU] - (wk[i, _U] * a_0 + wk[i, _U + 1] * a_1 + wk[i, _U + 2] * a_2
                             + wk[i, _U + 3] * a_3 + wk[i, _U + 4] * a_4
                             + wk[i, _U + 5] * a_5)) / wk[i, _D]
        out[i] = qdd
        ax = jf[i, 0] * qdd
        ay = jf[i, 1] * qdd
        az = jf[i, 2] * qdd
        if ji[i, 1] == 0:
            a_3 += ax
            a_4 += ay
            a_5 += az
        else:
            a_0 += ax
            a_1 += ay
            a_2 += az
        wk[i, _A] = a_0
        wk[i, _A + 1] = a_1
        wk[i, _A + 2] = a_2
        wk[i, _A + 3] = a_3
        wk[i, _A + 4] = a_4
        wk[i, _A + 5] = a_5
