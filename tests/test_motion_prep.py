"""Preparing recorded samples: filter phase, cycles, closure, range of motion, speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from problems import generic_robot

from mbcdr_pin import JointTrajectory, TrajectoryError
from mbcdr_pin.plan.gait import normative_gait_angles
from mbcdr_pin.plan.gait_events import heel_strike_offset
from mbcdr_pin.plan.motion_prep import (
    BLEND_FRACTION,
    PrepSettings,
    close_cycle,
    detect_period,
    lowpass,
    prepare_motion,
    range_violations,
    smoothstep,
    time_scaled,
)

DEG = math.pi / 180.0


def _fit_sine(t: np.ndarray, y: np.ndarray, f: float) -> tuple[float, float]:
    """Amplitude and phase of y = A sin(2 pi f t + phi), by least squares."""
    basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(a, b)), float(np.arctan2(b, a))


# --------------------------------------------------------------------------- the filter
@pytest.mark.parametrize("f", [1.0, 3.0])
def test_filter_has_zero_lag_and_the_butterworth_gain_on_a_sine(f):
    fs, fc = 100.0, 6.0
    t = np.arange(0.0, 6.0, 1.0 / fs)
    y = lowpass(np.sin(2 * np.pi * f * t)[:, None], 1.0 / fs, fc, periodic=False)[:, 0]
    inner = (t > 1.0) & (t < 5.0)  # away from the padded ends
    amp, phase = _fit_sine(t[inner], y[inner], f)
    assert abs(phase) < 1e-4  # zero phase: no lag at all
    # forward and backward: |H|^2 of a second-order Butterworth, 1 / (1 + (f / fc)^4),
    # with the bilinear transform's frequency warping (exact at the cutoff)
    warp = np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)
    assert amp == pytest.approx(1.0 / (1.0 + warp**4), abs=1e-4)
    # a lag of one sample would show as a phase of 2 pi f / fs
    assert abs(phase) < 0.05 * 2 * np.pi * f / fs


def test_filter_of_a_closed_cycle_is_periodic_and_zero_phase():
    fs = 50.0
    t = np.arange(51) / fs  # one 1 s cycle, the last sample closing it
    x = np.sin(2 * np.pi * t) + 0.3 * np.sin(2 * np.pi * 9 * t)  # 9 Hz: to be removed
    y = lowpass(x[:, None], 1 / fs, 6.0, periodic=True)[:, 0]
    assert y[-1] == y[0]
    amp, phase = _fit_sine(t[:-1], y[:-1], 1.0)
    assert abs(phase) < 1e-6 and amp == pytest.approx(1.0, abs=2e-3)
    amp9, _ = _fit_sine(t[:-1], y[:-1], 9.0)
    assert amp9 < 0.3 * 0.35  # -9 dB at 9 Hz for a 6 Hz cutoff, forward and backward


def test_filter_refuses_a_cutoff_above_nyquist():
    with pytest.raises(TrajectoryError, match="Nyquist"):
        lowpass(np.zeros((20, 1)), 0.1, 6.0, periodic=False)


# --------------------------------------------------------------------------- cycles
def test_period_of_noisy_strides_by_autocorrelation():
    rng = np.random.default_rng(3)
    fs, period = 100.0, 1.17
    t = np.arange(0.0, 3.6 * period, 1 / fs)
    x = normative_gait_angles(0.3 + t / period) + 2e-3 * rng.standard_normal((t.size, 3))
    found = detect_period(t, x)
    assert found is not None
    assert found[0] == pytest.approx(period, rel=0.01) and found[1] > 0.8
    assert detect_period(t[: int(1.3 * period * fs)], x[: int(1.3 * period * fs)]) is None


def test_heel_strike_is_found_on_shifted_normative_curves():
    period = 1.1
    t = np.linspace(0.0, period, 111)
    for shift in (0.0, 0.23, 0.5, 0.81):
        theta = normative_gait_angles(shift + t / period)
        offset, corr = heel_strike_offset(t, theta, period, [0, 1, 2])
        expected = ((1.0 - shift) % 1.0) * period
        d = min(abs(offset - expected), period - abs(offset - expected))
        assert d <= 0.006 * period and corr > 0.99


def test_closure_blend_removes_the_gap_smoothly():
    t = np.linspace(0.0, 2.0, 401)
    x = np.stack([np.sin(np.pi * t), 0.1 * t], axis=1)  # gaps 0 and 0.2
    closed, gap = close_cycle(t, x)
    np.testing.assert_allclose(gap, x[-1] - x[0])
    assert np.array_equal(closed[-1], closed[0])
    tb = t[-1] - BLEND_FRACTION * (t[-1] - t[0])
    before = t < tb
    np.testing.assert_array_equal(closed[before], x[before])  # untouched before the window
    # the blend is the quintic smoothstep: zero first and second derivatives at its ends
    u = np.array([0.0, 1.0])
    h = 1e-5
    d1 = (smoothstep(u + h) - smoothstep(u - h)) / (2 * h)
    d2 = (smoothstep(u + h) - 2 * smoothstep(u) + smoothstep(u - h)) / h**2
    assert np.all(np.abs(d1) < 1e-8) and np.all(np.abs(d2) < 1e-3)
    np.testing.assert_allclose(smoothstep(np.array([0.5])), [0.5])


def test_noisy_stride_is_closed_with_one_line(leg):
    """The issue's case: one 1.2 s stride at 100 Hz with 2e-4 rad noise."""
    rng = np.random.default_rng(7)
    t = np.arange(121) / 100.0
    theta = normative_gait_angles(t / 1.2) + 2e-4 * rng.standard_normal((t.size, 3))
    prep = prepare_motion(leg, t, theta, PrepSettings())
    assert prep.periodic and prep.trajectory.period == pytest.approx(1.2)
    lines = [n for n in prep.notes if n.startswith("closure")]
    assert len(lines) == 1 and "blended" in lines[0]
    th0, _, _ = prep.trajectory.evaluate(0.0)
    th1, _, _ = prep.trajectory.evaluate(1.2 - 1e-9)
    np.testing.assert_allclose(th0, th1, atol=1e-6)
    # the filtered curve stays within 0.5 deg of the clean one
    clean = normative_gait_angles(prep.trajectory.t / 1.2)
    assert np.max(np.abs(prep.trajectory.theta - clean)) < 0.5 * DEG


def test_one_cycle_of_noisy_strides_starts_at_heel_strike(leg):
    rng = np.random.default_rng(11)
    fs, period, start = 100.0, 1.2, 0.3  # the record starts at 30 % of a cycle
    t = np.arange(0.0, 3.5 * period, 1 / fs)
    theta = normative_gait_angles(start + t / period) + 2e-4 * rng.standard_normal((t.size, 3))

    def align(tt, xx, p):
        return heel_strike_offset(tt, xx, p, [0, 1, 2])[0], "heel strike"

    prep = prepare_motion(leg, t, theta, PrepSettings(), align=align)
    cyc = prep.info["cycle"]
    assert cyc["t1_s"] - cyc["t0_s"] == pytest.approx(period, rel=0.01)
    assert cyc["t0_s"] == pytest.approx((1 - start) * period, abs=0.02 * period)
    assert prep.periodic and prep.cycles == 1
    every = prepare_motion(leg, t, theta, PrepSettings(cycle="all"), align=align)
    assert every.cycles == 2 and every.trajectory.period == pytest.approx(2 * period, rel=0.01)


def test_generic_cycle_of_a_non_leg_model():
    arm = generic_robot("arm2_6c")
    mid = 0.5 * (arm.lower + arm.upper)
    amp = 0.15 * (arm.upper - arm.lower)
    t = np.arange(0.0, 5.0, 0.01)
    theta = mid + amp * np.stack([np.sin(2 * np.pi * t / 1.6),
                                  np.sin(4 * np.pi * t / 1.6 + 1.0)], axis=1)
    prep = prepare_motion(arm, t, theta, PrepSettings(filter_hz=None))
    cyc = prep.info["cycle"]
    assert cyc["t1_s"] - cyc["t0_s"] == pytest.approx(1.6, rel=0.01)
    assert "differ least" in cyc["how"] and prep.periodic


def test_an_open_motion_is_played_once_with_a_note():
    arm = generic_robot("arm2_6c")
    t = np.linspace(0.0, 2.0, 41)
    theta = arm.home + np.outer(t / 2.0, 0.2 * (arm.upper - arm.home))
    prep = prepare_motion(arm, t, theta, PrepSettings())
    assert not prep.periodic and not prep.trajectory.periodic
    assert any("not a cycle" in n and "from rest to rest" in n for n in prep.notes)
    with pytest.raises(TrajectoryError, match="is not a cycle"):
        prepare_motion(arm, t, theta, PrepSettings(cycle=(0.0, 2.0)))
    with pytest.raises(TrajectoryError, match="not inside the record"):
        prepare_motion(arm, t, theta, PrepSettings(cycle=(0.5, 3.0)))


# --------------------------------------------------------------------------- range of motion
def test_out_of_range_samples_are_reported_and_refused_or_clipped(leg):
    t = np.arange(121) / 100.0
    theta = normative_gait_angles(t / 1.2)
    knee = leg.joint_names.index("knee")
    lower = leg.lower[knee]
    theta[:, knee] = theta[:, knee] - 10.0 * DEG  # the knee hyperextends near 97 %
    expected = np.flatnonzero(theta[:, knee] < lower - 1e-12)  # rounding is not a violation
    assert expected.size > 0
    bad = range_violations(leg, t, theta)
    assert [(v.joint, v.side) for v in bad] == [("knee", "lower")]
    v = bad[0]
    assert v.count == expected.size
    assert v.first_t == pytest.approx(t[expected[0]]) and v.last_t == pytest.approx(
        t[expected[-1]])
    assert v.worst == pytest.approx(theta[:, knee].min())
    with pytest.raises(TrajectoryError, match=r"knee .* deg at t = .*lower limit -5.00 deg"):
        prepare_motion(leg, t, theta, PrepSettings(filter_hz=None))
    prep = prepare_motion(leg, t, theta, PrepSettings(filter_hz=None, out_of_range="clip"))
    assert any(n.startswith("clipped") and "knee" in n for n in prep.notes)
    dense = np.linspace(0.0, 1.2, 5001)
    th, _, dd = prep.trajectory.evaluate(dense)
    assert th[:, knee].min() >= lower - 1e-9
    # the clipped cycle reaches the limit without a corner: bounded acceleration
    assert np.max(np.abs(dd[:, knee])) < 400.0


def test_out_of_range_on_a_non_leg_model():
    pend = generic_robot("pendulum_3c")
    t = np.linspace(0.0, 1.0, 101)
    theta = (0.2 + 0.9 * np.sin(2 * np.pi * t))[:, None]  # beyond +1 rad near 25 %
    with pytest.raises(TrajectoryError, match="swing .* upper limit"):
        prepare_motion(pend, t, theta, PrepSettings(filter_hz=None))
    prep = prepare_motion(pend, t, theta, PrepSettings(filter_hz=None, out_of_range="clip"))
    th, _, _ = prep.trajectory.evaluate(np.linspace(0, 1, 2001))
    assert th.max() <= 1.0 + 1e-9


# --------------------------------------------------------------------------- speed
def test_time_scaling_scales_rates_by_f_and_accelerations_by_f_squared():
    t = np.linspace(0.0, 1.0, 21)
    theta = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) ** 3], axis=1)
    theta[-1] = theta[0]
    traj = JointTrajectory(t, theta, periodic=True)
    for F in (0.4, 2.5):
        fast = time_scaled(traj, F)
        assert fast.period == pytest.approx(1.0 / F)
        tt = np.linspace(0.0, 1.0 / F, 37)
        a, da, dda = fast.evaluate(tt)
        b, db, ddb = traj.evaluate(F * tt)
        np.testing.assert_allclose(a, b, atol=1e-12)
        np.testing.assert_allclose(da, F * db, atol=1e-10)
        np.testing.assert_allclose(dda, F**2 * ddb, atol=1e-8)


def test_speed_setting_slows_the_prepared_cycle(leg):
    t = np.arange(61) / 50.0
    theta = normative_gait_angles(t / 1.2)
    slow = prepare_motion(leg, t, theta, PrepSettings(speed=0.5))
    assert slow.trajectory.period == pytest.approx(2.4)
    assert slow.trajectory.t[1] - slow.trajectory.t[0] <= 1e-3 + 1e-12  # resampled
    assert any(n.startswith("speed x0.5") for n in slow.notes)
