"""The loop's compiled kernels against the forms they replace, and the in-loop split.

Each kernel is checked against an independent computation: the chain's kinematics and
articulated-body dynamics against Pinocchio's, the plant's batched tick against the
reference kernel's steps, the tension kernel against the plain-Python closed form
(bitwise: the same operations), the estimator's, the supervisor's and the sensors'
kernels against their numpy forms, and a closed-loop run with every kernel against the
same run with none.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import problems
import pytest

from mbcdr_pin.control import tick_kernel
from mbcdr_pin.estimation import fk_kernel
from mbcdr_pin.model import chain_kernel
from mbcdr_pin.report.metrics import SPLIT_KEYS, summarize
from mbcdr_pin.safety import check_kernel
from mbcdr_pin.sim import plant_kernel, sensor_kernel
from mbcdr_pin.sim.loop import LOOP_SPLIT
from mbcdr_pin.sim.plant import Plant, static_pretension
from mbcdr_pin.sim.sensors import Encoder, LoadCell
from mbcdr_pin.tension import TensionSolver
from mbcdr_pin.tension import kernels as tension_kernels

MODELS = ["leg", *problems.MODEL_NAMES]


@pytest.fixture(autouse=True)
def _numba():
    pytest.importorskip("numba")
    assert plant_kernel.compiled() is not None, plant_kernel.numba_status()


def _robot(name):
    return problems.leg_robot() if name == "leg" else problems.generic_robot(name)


@pytest.mark.parametrize("name", MODELS)
def test_chain_kinematics_and_aba_match_pinocchio(name):
    robot = _robot(name)
    model = robot.model
    data = model.createData()
    packed = chain_kernel.pack_chain(model)
    assert not isinstance(packed, str), packed
    jf, ji, grav = packed
    k = plant_kernel.compiled()
    assert k is not None
    n = model.nv
    wk = np.zeros((n, chain_kernel.WK_COLUMNS))
    X, J, qdd = np.zeros((n + 1, 12)), np.zeros((6, n)), np.zeros(n)
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = robot.lower + (robot.upper - robot.lower) * rng.random(n)
        v, tau = rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
        k["chain_fk"](q, jf, ji, wk, X, J)
        k["chain_aba"](v, tau, jf, ji, grav, wk, qdd)
        expected = pin.aba(model, data, q, v, tau)
        scale = max(1.0, float(np.abs(expected).max()))
        assert np.abs(qdd - expected).max() <= 1e-12 * scale
        pin.computeJointJacobians(model, data, q)
        for i in range(1, model.njoints):
            M = data.oMi[i]
            assert np.allclose(X[i, :9].reshape(3, 3, order="F"), M.rotation, atol=1e-14)
            assert np.allclose(X[i, 9:], M.translation, atol=1e-14)
        assert np.allclose(J, np.asarray(data.J).reshape(6, n), atol=1e-14)


@pytest.mark.parametrize("name", ["leg", "prismatic_revolute", "arm2_6c"])
def test_batched_tick_matches_the_reference_steps(name):
    # a control tick of two sub-steps in one call, with an external torque that changes
    # within the tick, against two steps of the reference kernel
    robot = _robot(name)
    theta = robot.home + 0.03 * (robot.upper - robot.lower)
    q0, T0, status = static_pretension(robot, theta)
    assert status == "optimal"

    def ext(t):
        return np.full(robot.n_dof, 0.3 * math.sin(40.0 * t))

    fast = Plant(robot, kernel="numba", tau_ext=ext)
    ref = Plant(robot, kernel="reference", tau_ext=ext)
    assert fast.batched and not ref.batched
    x0 = ref.pack(theta, 0.3 * np.ones(robot.n_dof), q0, np.zeros(robot.n_cables))
    rng = np.random.default_rng(2)
    for p in (fast, ref):
        p.reset(x0, tau=-p.r * T0)
    for _ in range(100):
        tau = -fast.r * T0 * (1.0 + 0.3 * rng.standard_normal(robot.n_cables))
        np.testing.assert_array_equal(fast.set_torque(tau), ref.set_torque(tau))
        obs_f, obs_r = fast.observe(), ref.observe()
        for a, b in zip(obs_f, obs_r, strict=True):
            if b is not None:
                assert np.abs(a - b).max() <= 1e-10 * max(1.0, float(np.abs(b).max()))
        fast.advance(2)
        ref.advance(2)
        assert fast.t == pytest.approx(ref.t, abs=1e-15)
        assert np.abs(fast.x - ref.x).max() <= 1e-10 * max(1.0, float(np.abs(ref.x).max()))


def test_tension_kernel_is_the_closed_form_bitwise():
    lo, hi = np.full(4, 10.0), np.array([300.0, 250.0, 300.0, 200.0])
    for objective in ("mid_range", "min_norm"):
        s = TensionSolver(3, 4, lo, hi, objective=objective, method="auto")
        k = tension_kernels.compiled()
        assert k is not None
        cst = s.kernel_constants
        rng = np.random.default_rng(4)
        codes = set()
        for _ in range(4000):
            W = rng.normal(size=(3, 4))
            if rng.random() < 0.01:
                W[2] = W[1]                              # rank deficient
            U = rng.normal(size=3) * 40.0
            out = np.zeros(4)
            code = k["solve_3x4"](W, U, cst, out)
            r = s._cf.solve(W, U)
            codes.add(code)
            if code == tension_kernels.OK:
                assert not isinstance(r, str)
                assert out.tolist() == r[0]
            else:
                assert r == {tension_kernels.INFEASIBLE: "infeasible",
                             tension_kernels.RANK_DEFICIENT: "rank_deficient"}[code]
        assert codes == {0, 1, 2}


def _disabled(monkeypatch):
    for mod in (tension_kernels, tick_kernel, fk_kernel, check_kernel, sensor_kernel,
                plant_kernel):
        monkeypatch.setattr(mod, "compiled", lambda: None)


def test_estimator_kernel_matches_the_numpy_form(monkeypatch):
    from mbcdr_pin.estimation import ForwardKinematicsEstimator
    robot = problems.leg_robot()
    fast = ForwardKinematicsEstimator(robot, 1e-3, 250.0)
    _disabled(monkeypatch)
    slow = ForwardKinematicsEstimator(robot, 1e-3, 250.0)
    ref = problems.leg_reference(np.arange(300) * 1e-3, robot)
    rng = np.random.default_rng(5)
    P = np.linalg.pinv(np.asarray(ref.W).transpose(0, 2, 1))
    theta0 = np.asarray(ref.theta[0])
    q = (robot.cable_lengths(theta0) - robot.winch.rho0) / robot.winch.r
    T = np.full(robot.n_cables, 80.0)
    for est in (fast, slow):
        est.initialise(q, np.zeros(robot.n_cables), T, theta0)
    for k in range(1, 300):
        th = np.asarray(ref.theta[k]) + 1e-4 * rng.standard_normal(robot.n_dof)
        T = 80.0 + 5.0 * rng.standard_normal(robot.n_cables)
        if k % 50 == 0:
            T[1] = 1.0                                   # a slack reading: the exact path
        if k % 70 == 0:
            th = th + 3e-3                               # a long step: exact iterations
        q = (robot.cable_lengths(th) - T / robot.stiffness - robot.winch.rho0) / robot.winch.r
        a = fast.update(q, np.zeros(robot.n_cables), T, P[k]).copy()
        b = slow.update(q, np.zeros(robot.n_cables), T, P[k])
        assert np.abs(a - b).max() <= 1e-11 * max(1.0, float(np.abs(b).max()))
        assert fast.iterations == slow.iterations and fast.taut == slow.taut


def test_supervisor_kernel_matches_the_numpy_form():
    k = check_kernel.compiled()
    assert k is not None
    rng = np.random.default_rng(6)
    m, n, p = 4, 3, 1
    nz = 9 * m + 2 * n + p + 1
    rows, n_check = 40 + 4 * m, 40
    S = rng.normal(size=(rows, nz))
    for trial in range(20):
        y = np.zeros(rows)
        c_rest = y[n_check + m:]
        c_rest[:] = rng.normal(size=3 * m)
        parts = [rng.normal(size=s) for s in (m, m, m, 2 * n)]
        Zj, f = rng.normal(size=(p, m)), rng.normal(size=m)
        tau, tau_ap, dq_ref = rng.normal(size=m), rng.normal(size=m), rng.normal(size=m)
        if trial == 3:
            parts[0][1] = np.nan                         # a NaN reading
        r = Zj @ f
        z_exp = np.concatenate([*parts, r, tau, tau_ap, c_rest, dq_ref, [1.0]])
        y_exp = S @ z_exp
        z, r_out = np.zeros(nz), np.zeros(p)
        low = k["evaluate"](Zj, f, r_out, *parts, tau, tau_ap, c_rest, dq_ref, S, z, y,
                            n_check)
        np.testing.assert_allclose(z, z_exp, rtol=0, atol=0)
        np.testing.assert_allclose(y, y_exp, rtol=1e-13, atol=1e-12)
        if trial == 3:
            assert math.isnan(low)
        else:
            assert low == pytest.approx(y_exp[:n_check].min(), rel=1e-13, abs=1e-12)


def test_sensor_kernels_match_the_numpy_forms(monkeypatch):
    m = 4
    fast_e, fast_c = Encoder(m, cutoff_hz=120.0), LoadCell(m, cutoff_hz=300.0)
    slow_e, slow_c = Encoder(m, cutoff_hz=120.0), LoadCell(m, cutoff_hz=300.0)
    for e in (fast_e, slow_e):
        e.reset(np.zeros(m), 1e-3)
    for c in (fast_c, slow_c):
        c.reset(np.full(m, 50.0), 1e-3)
    assert fast_e._kernel is not None and fast_c._kernel is not None
    slow_e._kernel = None                                # the numpy forms
    slow_c._kernel = None
    rng = np.random.default_rng(8)
    for _ in range(200):
        q = rng.normal(size=m)
        a, b = fast_e.measure(q), slow_e.measure(q)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        T = 50.0 + rng.normal(size=m)
        np.testing.assert_array_equal(fast_c.measure(T), slow_c.measure(T))


@pytest.mark.slow
def test_a_run_with_every_kernel_is_the_run_without(monkeypatch):
    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import run_scenario

    robot = problems.leg_robot()
    options = merge_options(robot, "nominal", {"duration": 0.4})
    (fast,) = run_scenario(robot, options)
    _disabled(monkeypatch)
    (slow,) = run_scenario(robot, options)
    assert fast.result.meta.controller_tick_us_median is not None
    for key in ("theta", "q", "T", "tau", "theta_hat"):
        a, b = fast.result.arrays[key], slow.result.arrays[key]
        assert np.abs(a - b).max() <= 1e-9 * max(1.0, float(np.abs(b).max())), key
    sa, sb = summarize(fast.result), summarize(slow.result)
    for key in ("rms_error_theta_rad", "tension_min_n", "tension_max_n", "torque_max_nm"):
        assert sa[key] == pytest.approx(sb[key], rel=1e-8), key
    # the in-loop split: every part timed, and the loop's cost per plant step
    assert list(SPLIT_KEYS) == list(LOOP_SPLIT)
    assert all(sa[SPLIT_KEYS[part]] > 0.0 for part in LOOP_SPLIT)
    assert list(fast.result.meta.loop_split_us_median) == list(LOOP_SPLIT)
    meta = fast.result.meta
    steps = (len(fast.result.arrays["t"]) - 1) * round(meta.dt_control / meta.dt_plant)
    assert sa["loop_us_per_plant_step"] * steps == pytest.approx(
        meta.wall_time_s * 1e6, rel=0.01)


def test_chunks_compressed_off_the_loop_read_back_as_written(tmp_path):
    # whole chunks go through _encode and write_direct_chunk, a partial one through
    # h5py; any HDF5 reader (h5py here) decompresses both with the datasets' filters
    import h5py

    from mbcdr_pin.sim.result_file import FileSink

    rng = np.random.default_rng(9)
    blocks = [{"t": rng.normal(size=rows), "attach": rng.normal(size=(rows, 4, 3)),
               "status": rng.integers(0, 3, rows).astype(np.int8),
               "tick_ns": rng.integers(0, 10**6, rows)} for rows in (16, 8, 5)]
    sink = FileSink(tmp_path / "r.h5", chunk_rows=8)
    for b in blocks:
        sink.append(b)
    np.testing.assert_array_equal(sink.column("t")[:24],
                                  np.concatenate([b["t"] for b in blocks[:2]]))
    sink.finish({"joint_names": []})
    with h5py.File(tmp_path / "r.h5", "r") as f:
        for name in ("t", "attach", "status"):
            ds = f[name]
            assert ds.compression == "gzip" and ds.shuffle
            np.testing.assert_array_equal(ds[()], np.concatenate([b[name] for b in blocks]))
        np.testing.assert_array_equal(f["timing/tick_ns"][()],
                                      np.concatenate([b["tick_ns"] for b in blocks]))


@pytest.mark.slow
@pytest.mark.parametrize("busy", [True, False])
def test_the_overrun_monitor_reads_cpu_time_not_waits(busy):
    # a tick that computes for 3 ms overruns its 1 ms; one that waits 3 ms does not (the
    # loop reads the CPU clock only when the wall time could be over the limit)
    import time as _time

    from mbcdr_pin.sim.scenarios import plan_scenario, run_planned

    robot = problems.leg_robot()
    (planned,) = plan_scenario(robot, "nominal")
    planned = planned.__class__(**{**planned.__dict__, "duration": 0.02})
    ctrl = planned.controller
    inner = ctrl.tick

    def slow_tick(k, t, q, dq, T):
        if k == 5:
            if busy:
                end = _time.thread_time() + 3e-3
                while _time.thread_time() < end:
                    pass
            else:
                _time.sleep(3e-3)
        return inner(k, t, q, dq, T)

    ctrl.tick = slow_tick
    try:
        res = run_planned(planned).result
    finally:
        del ctrl.tick
    overruns = [e for e in res.meta.safety["events"] if e["kind"] == "overrun"]
    assert len(overruns) == (1 if busy else 0), overruns
