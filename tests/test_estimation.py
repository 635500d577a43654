"""The estimator (forward kinematics from encoders and load cells) and the load cells.

The truth is the plant's own state, recorded by the loop; the estimator sees only the
encoders' readings and the load cells' tensions. Issue 11: noise-free sensors must give
the posture within 1e-6 rad, on the leg and on a redundant layout (m - n >= 2); with
4096-count encoders and 0.5 N of load-cell noise the error is reported and held to the
bound that the sensors' resolution implies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from problems import generic_robot, leg_robot

from mbcdr_pin.estimation import ForwardKinematicsEstimator
from mbcdr_pin.estimation.noise import SensorNoise, kalman_gain
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario
from mbcdr_pin.sim.sensors import Encoder, LoadCell

#: The stretch filter starts settled on the first tensions (T/k), while the cables'
#: damping force c*d(delta)/dt is not zero on a moving limb: the start-up error decays
#: with the filter's time constant c/k (1 ms on the shipped cables). Ticks skipped.
START_UP_TICKS = 10


def _recorded(name: str):
    robot = leg_robot() if name == "leg" else generic_robot(name)
    res = run_scenario(robot, "nominal", controller="smc")[0].result
    return robot, res.arrays


@pytest.fixture(scope="module", params=["leg", "arm2_6c", "prismatic_revolute"])
def recorded(request):
    return (request.param, *_recorded(request.param))


def _estimate(robot, a, q_meas, T_meas, *, quasi: bool):
    """Run the estimator along recorded readings; returns theta_hat (K, n)."""
    K, n = a["t"].size, robot.n_dof
    est = ForwardKinematicsEstimator(robot, float(a["t"][1] - a["t"][0]), None)
    P = np.linalg.pinv(np.array([robot.cable_jacobian(th) for th in a["theta_d"]])) \
        if quasi else None
    out = np.empty((K, n))
    out[0] = est.initialise(q_meas[0], a["dq"][0], T_meas[0], a["theta_d"][0])
    est.update(q_meas[0], a["dq"][0], T_meas[0])          # the same sample: no change
    for k in range(1, K):
        x = est.update(q_meas[k], a["dq"][k], T_meas[k], None if P is None else P[k])
        out[k] = x[:n]
    return out, est


@pytest.mark.slow
@pytest.mark.parametrize("quasi", [False, True], ids=["exact", "quasi-newton"])
def test_noise_free_estimate_within_1e6(recorded, quasi, capsys):
    name, robot, a = recorded
    m, n = robot.n_cables, robot.n_dof
    th_hat, est = _estimate(robot, a, a["q_meas"], a["T"], quasi=quasi)
    err = np.abs(th_hat - a["theta"])
    worst = float(err[START_UP_TICKS:].max())
    with capsys.disabled():
        print(f"\n{name} (m - n = {m - n}, {'quasi-Newton' if quasi else 'exact'}): max "
              f"|theta_hat - theta| after {START_UP_TICKS} ticks {worst:.2e}, first ticks "
              f"{float(err[:START_UP_TICKS].max()):.2e}")
    assert worst <= 1e-6
    assert est.residual < 1e-7          # the lengths are explained to 0.1 um
    assert 1 <= est.iterations <= est.max_iter


def test_redundant_layout_is_covered():
    robot = generic_robot("arm2_6c")
    assert robot.n_cables - robot.n_dof >= 2


@pytest.mark.slow
def test_quantised_encoders_and_noisy_load_cells(capsys):
    """4096 counts/rev and 0.5 N: the error is reported, and it stays within three times
    the RMS that the sensors' resolution predicts through the least-squares map."""
    robot, a = _recorded("leg")
    enc = Encoder(robot.n_cables, resolution=4096, noise_std=0.0, cutoff_hz=None)
    enc.reset(a["q"][0], 1e-3, dq0=a["dq"][0])
    cells = LoadCell(robot.n_cables, noise_std=0.5, seed=3)
    cells.reset(a["T"][0], 1e-3)
    q_meas = np.array([enc.measure(q)[0].copy() for q in a["q"]])
    T_meas = np.array([cells.measure(T).copy() for T in a["T"]])
    th_hat, _ = _estimate(robot, a, q_meas, T_meas, quasi=True)
    err = th_hat - a["theta"]
    rms = np.sqrt(np.mean(err[START_UP_TICKS:] ** 2, axis=0))
    # prediction: length noise per cable = r * quantum / sqrt(12) (uniform rounding) plus
    # 0.5 N / k (the stretch, before the filter's smoothing), mapped by J_c^+
    r, k = robot.winch.r, robot.stiffness
    sigma = np.sqrt((r * 2.0 * math.pi / 4096) ** 2 / 12.0 + (0.5 / k) ** 2)
    P = [np.linalg.pinv(robot.cable_jacobian(th)) for th in a["theta_d"][::100]]
    predicted = np.max([np.sqrt((Pk ** 2) @ sigma ** 2) for Pk in P], axis=0)
    with capsys.disabled():
        print(f"\nleg, 4096-count encoders and 0.5 N load-cell noise: RMS theta_hat error "
              f"per joint {np.array2string(rms, precision=2)} rad, max "
              f"{float(np.abs(err[START_UP_TICKS:]).max()):.2e} rad; predicted RMS "
              f"{np.array2string(predicted, precision=2)} rad")
    assert np.all(rms <= 3.0 * predicted)
    assert np.all(rms >= 0.1 * predicted)       # the noise does reach the estimate


@pytest.mark.slow
def test_a_slack_cable_is_left_out():
    """A cable that reads no tension says nothing of the posture: its length is not used,
    and with m - 1 >= n taut cables the estimate stays exact."""
    robot, a = _recorded("arm2_6c")
    q_meas = a["q_meas"].copy()
    T_meas = a["T"].copy()
    q_meas[:, 0] += 0.3                  # cable 0 paid out far more: slack
    T_meas[:, 0] = 0.0
    th_hat, est = _estimate(robot, a, q_meas, T_meas, quasi=True)
    assert est.taut == robot.n_cables - 1
    assert float(np.abs(th_hat - a["theta"])[START_UP_TICKS:].max()) <= 1e-6


@pytest.mark.slow
def test_load_cell_bias_moves_the_estimate_as_predicted():
    """The estimator uses the readings, not the plant: a bias b on every cell reads as a
    stretch b/k, i.e. a length error, and shifts the estimate by -J_c^+ (b/k) (eq. 17:
    d rho = -J_c d theta)."""
    robot, a = _recorded("leg")
    bias = 5.0
    th_hat, _ = _estimate(robot, a, a["q_meas"], a["T"] + bias, quasi=True)
    k = 1000
    shift = -np.linalg.pinv(robot.cable_jacobian(a["theta"][k])) @ (bias / robot.stiffness)
    np.testing.assert_allclose(th_hat[k] - a["theta"][k], shift, rtol=0.02, atol=2e-6)


# ----------------------------------------------------------------------------------------
# Load cells
# ----------------------------------------------------------------------------------------
def test_load_cell_bandwidth_is_minus_3db_at_cutoff():
    fc, dt = 20.0, 1e-3
    cell = LoadCell(1, cutoff_hz=fc)
    t = np.arange(0, 2.0, dt)
    x = np.sin(2 * math.pi * fc * t)
    cell.reset(np.zeros(1), dt)
    y = np.array([cell.measure(np.array([v]))[0] for v in x])
    amp = np.sqrt(2.0) * np.sqrt(np.mean(y[1000:] ** 2))
    assert amp == pytest.approx(1.0 / math.sqrt(2.0), rel=0.03)


def test_load_cell_noise_bias_and_resolution():
    cell = LoadCell(3, noise_std=0.5, bias=[1.0, -2.0, 0.0], resolution=0.1, seed=7)
    T = np.array([50.0, 100.0, 150.0])
    cell.reset(T, 1e-3)
    y = np.array([cell.measure(T).copy() for _ in range(20000)])
    np.testing.assert_allclose(y.mean(axis=0) - T, [1.0, -2.0, 0.0], atol=0.02)
    np.testing.assert_allclose(y.std(axis=0), np.sqrt(0.5 ** 2 + 0.1 ** 2 / 12), rtol=0.03)
    steps = y / 0.1
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    again = LoadCell(3, noise_std=0.5, bias=[1.0, -2.0, 0.0], resolution=0.1, seed=7)
    again.reset(T, 1e-3)
    np.testing.assert_array_equal(again.measure(T), y[0])    # the same seed, the same noise


def test_ideal_load_cell_reads_the_truth():
    cell = LoadCell(2)
    cell.reset(np.array([3.0, 4.0]), 1e-3)
    np.testing.assert_array_equal(cell.measure(np.array([5.0, 6.0])), [5.0, 6.0])


# --------------------------------------------------------------------------------------
# Noisy sensors: the noise models and the Kalman filter (mbcdr_pin/estimation/noise.py)
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_noise_models_match_sampled_sensor_noise():
    """The encoders' error variance and the stretch filter's stationary gain, against
    the sensors and the estimator themselves, sampled."""
    robot, a = _recorded("leg")
    m = robot.n_cables
    step, std = 2.0 * math.pi / 4096, 0.5 * 2.0 * math.pi / 4096
    noise = SensorNoise(step, std, 0.5, None)
    enc = Encoder(m, resolution=4096, noise_std=std, cutoff_hz=None, seed=5)
    q = a["q"][0] + np.linspace(0.0, 3.0, 10000)[:, None] * np.ones(m)   # a slow sweep
    enc.reset(q[0], 1e-3)
    err = np.array([enc.measure(qk)[0] - qk for qk in q[1:]])
    assert np.var(err) == pytest.approx(noise.encoder_var, rel=0.05)
    # the stretch filter of the estimator on constant tensions with 0.5 N of noise
    est = ForwardKinematicsEstimator(robot, 1e-3, None)
    T0 = a["T"][0]
    est.reset(a["theta"][0], None, T0)
    rng = np.random.default_rng(7)
    pinv = np.linalg.pinv(robot.cable_jacobian(a["theta"][0]))
    out = []
    for _ in range(6000):
        est.update(a["q_meas"][0], a["dq"][0], T0 + rng.normal(0.0, 0.5, m), pinv)
        out.append(est.delta - T0 / robot.stiffness)
    s_delta = np.std(np.array(out)[100:], axis=0)
    only_cells = SensorNoise(None, 0.0, 0.5, None)
    predicted = only_cells.length_std(robot.winch.r, robot.stiffness, robot.damping, 1e-3)
    np.testing.assert_allclose(s_delta, predicted, rtol=0.05)
    # and both together are what the lengths carry
    both = noise.length_std(robot.winch.r, robot.stiffness, robot.damping, 1e-3)
    np.testing.assert_allclose(both ** 2, (robot.winch.r ** 2) * noise.encoder_var
                               + predicted ** 2, rtol=1e-12)


@pytest.mark.parametrize("index", [0.01, 0.3, 3.0])
def test_kalman_gain_is_the_alpha_beta_closed_form(index):
    """One joint, one length: the steady state of the piecewise-constant white
    acceleration model is the alpha-beta filter of tracking index
    lam = sigma_a dt^2 / sigma_z (Kalata 1984): alpha = -(lam^2 + 8 lam - (lam + 4)
    sqrt(lam^2 + 8 lam))/8, beta = (lam^2 + 4 lam - lam sqrt(lam^2 + 8 lam))/4."""
    dt, s_z = 1e-3, 1e-4
    s_a = index * s_z / dt ** 2
    # a posture noise s_z from one cable of unit arm: J_c^+ = [1], sigma_rho = s_z
    noise = SensorNoise(None, s_z, s_a, None)      # r = 1: sigma_q = s_z; M^-1 W = [1]
    g = kalman_gain(noise, dt=dt, pinv=np.ones((1, 1)), accel_map=np.ones((1, 1)),
                    gravity_accel=np.zeros(1), r=np.ones(1), k=np.full(1, 1e30),
                    c=np.zeros(1))
    lam = index
    root = math.sqrt(lam * lam + 8.0 * lam)
    alpha = -(lam * lam + 8.0 * lam - (lam + 4.0) * root) / 8.0
    beta = (lam * lam + 4.0 * lam - lam * root) / 4.0
    np.testing.assert_allclose(g.K[:, 0], [alpha, beta / dt], rtol=1e-6)
    assert np.all(np.linalg.eigvalsh(g.P) > 0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["leg", "arm2_6c", "prismatic_revolute"])
def test_kalman_filter_meets_its_covariance_and_beats_the_lengths(name, capsys):
    """The noise scenario's sensors with the default controller: the logged estimate's
    error matches the filter's posterior standard deviation, and is smaller than the
    error of the posture the lengths alone give (the rate filter's estimate, run on the
    same logged readings)."""
    robot = leg_robot() if name == "leg" else generic_robot(name)
    opts = merge_options(robot, "noise", {"duration": 0.6, "safety": False})
    res = run_scenario(robot, opts)[0].result
    est = res.meta.controller["estimator"]
    assert est["fusion"] == "kalman"
    a = res.arrays
    skip = 150
    rms = np.sqrt(np.mean((a["theta_hat"] - a["theta"])[skip:] ** 2, axis=0))
    std = np.array(est["kalman"]["theta_std"])
    lengths_only, _ = _estimate(robot, a, a["q_meas"], a["T_meas"], quasi=True)
    rms_fk = np.sqrt(np.mean((lengths_only - a["theta"])[skip:] ** 2, axis=0))
    with capsys.disabled():
        print(f"\n{name}, noisy sensors: RMS estimate error {np.array2string(rms, precision=2)}"
              f", filter's sigma {np.array2string(std, precision=2)}, lengths alone "
              f"{np.array2string(rms_fk, precision=2)}")
    assert np.all(rms <= 1.5 * std) and np.all(rms >= 0.5 * std)
    assert np.all(rms < 0.8 * rms_fk)
