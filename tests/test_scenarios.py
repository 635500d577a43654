"""Closed loop on the default leg, cables and gait: the acceptance scenarios.

These runs use the shipped cables.yaml. They need a tensionable layout (feasible along
the default gait with t_min = 10 N): with an infeasible layout the planned tensions
cannot hold the leg and the cables go slack.
"""

from __future__ import annotations

import json
import math
from typing import NamedTuple

import numpy as np
import pytest

from mbcdr_pin import CableRobot
from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.control import SlidingModeController
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.plan.gait import gait_trajectory
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.report.metrics import CONDITIONAL_KEYS, SUMMARY_KEYS, summarize
from mbcdr_pin.report.outputs import write_outputs
from mbcdr_pin.sim.loop import simulate
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.plant import Plant
from mbcdr_pin.sim.result import FIELDS, Result
from mbcdr_pin.sim.scenario_presets import SCENARIOS
from mbcdr_pin.sim.scenarios import run_scenario

DEG = math.pi / 180.0


def show(capsys, title, summary):
    with capsys.disabled():
        print(f"\n{title}: " + json.dumps({k: (round(v, 6) if isinstance(v, float) else v)
                                           for k, v in summary.items()}))


@pytest.fixture(scope="module")
def robot():
    return CableRobot.from_files(None, default_cables())


@pytest.fixture(scope="module")
def convergence(robot):
    (r,) = run(robot, "convergence")
    return r


class Run(NamedTuple):
    label: str
    result: Result
    summary: dict


def run(robot, scenario, **cli):
    """Run a preset with command-line-like overrides; each run with its summary."""
    return [Run(r.label, r.result, summarize(r.result))
            for r in run_scenario(robot, merge_options(robot, scenario, cli))]


def external_torque(robot, res):
    """The joint torque that neither the cables nor the limb's own dynamics explain,
    from the logged arrays and the nominal model: tau_ext = M(theta) ddtheta + h(theta,
    dtheta) - W(theta) T (the joint equation of motion, M ddtheta + h = W T + tau_ext),
    with ddtheta by differences between ticks, at their midpoints. Returns (t, tau_ext)."""
    t, th, dth, T = res.t, res.theta, res.dtheta, res.T
    dd = np.diff(dth, axis=0) / np.diff(t)[:, None]
    mid = [0.5 * (a[1:] + a[:-1]) for a in (t, th, dth, T)]
    tau = [robot.mass_matrix(a) @ d + robot.nonlinear_effects(a, b)
           - robot.structure_matrix(a) @ c for a, b, c, d in zip(*mid[1:], dd, strict=True)]
    return mid[0], np.array(tau)


def after_convergence(r):
    conv = r.summary["convergence_time_s"]
    assert conv is not None, "the winch error never stayed below 1e-3 rad"
    return r.result.t >= conv


# --------------------------------------------------------------------------------------
# convergence: the paper's claim (about 0.075 s) and the state after it
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_convergence_time_matches_the_paper(convergence, capsys):
    show(capsys, "convergence (default controller)", convergence.summary)
    conv = convergence.summary["convergence_time_s"]
    assert conv is not None and conv <= 0.1


@pytest.mark.slow
def test_convergence_time_does_not_regress(convergence):
    # what the corrected SMC achieves now (0.255 s measured); guards against regressions
    conv = convergence.summary["convergence_time_s"]
    assert conv is not None and conv <= 0.3


def test_convergence_then_tracks_without_slack(convergence, robot, capsys):
    s = convergence.summary
    with capsys.disabled():
        print(f"\nconvergence transient: {s['slack_events']} slack ticks before convergence "
              f"at {s['convergence_time_s']} s")
    after = after_convergence(convergence)
    res = convergence.result
    e_theta = (res.theta - res.theta_d)[after]
    assert np.sqrt(np.mean(e_theta**2)) <= 0.5 * DEG
    assert s["rms_error_theta_rad"] <= 0.5 * DEG
    assert s["slack_events_after_convergence"] == 0
    T = res.T[after]
    assert np.all(T >= robot.t_min)
    assert np.all(T <= 1.1 * robot.t_max)
    # the initial error follows from the geometry: the leg 0.05 rad off, at rest
    np.testing.assert_allclose(res.theta[0] - res.theta_d[0], [0.05, 0.05, 0.0], atol=1e-12)
    np.testing.assert_array_equal(res.dtheta[0], 0.0)
    assert np.max(np.abs(res.q[0] - res.q_task[0])) > 1e-2     # off the task's reference


# --------------------------------------------------------------------------------------
# nominal: three cycles, no slack at all
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_nominal_has_no_slack(robot, capsys):
    (r,) = run(robot, "nominal")
    show(capsys, "nominal (SMC)", r.summary)
    res = r.result
    assert res.duration == pytest.approx(7.5)                  # three 2.5 s gait cycles
    k = round(2.5 / (res.t[1] - res.t[0]))                     # ticks per cycle
    np.testing.assert_allclose(res.theta_d[k:2 * k], res.theta_d[:k], atol=1e-9)
    np.testing.assert_array_equal(res.theta[0], res.theta_d[0])   # starts on the reference
    np.testing.assert_array_equal(res.q_meas, res.q)           # ideal encoders
    np.testing.assert_array_equal(res.T_meas, res.T)           # ideal load cells
    assert r.summary["slack_events"] == 0
    assert r.summary["infeasible_ticks"] == 0
    assert r.summary["rms_error_theta_rad"] <= 0.5 * DEG


# --------------------------------------------------------------------------------------
# mass-mismatch: the plant +-20 %, the controller nominal (one cycle each)
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_mass_mismatch_smc_tracks(robot, capsys):
    smc = run(robot, "mass-mismatch", duration=2.5)
    pd = run(robot, "mass-mismatch", duration=2.5, controller="pd")
    assert [r.label for r in smc] == ["mass+20%", "mass-20%"]
    for a, b in zip(smc, pd, strict=True):
        show(capsys, f"{a.label} SMC", a.summary)
        show(capsys, f"{b.label} PD ", b.summary)
        assert a.result.meta["mass_factor"] in (1.2, 0.8)
    for a, b in zip(smc, pd, strict=True):
        assert a.summary["rms_error_theta_rad"] <= 1.0 * DEG
        assert a.summary["slack_events"] == 0
        assert a.summary["infeasible_ticks"] == 0
        # the sliding-mode terms reject the model error better than the PD baseline
        assert a.summary["rms_error_theta_rad"] < b.summary["rms_error_theta_rad"]


# --------------------------------------------------------------------------------------
# the other presets, briefly
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_disturbance_is_rejected(robot, capsys):
    (r,) = run(robot, "disturbance", duration=2.5)
    show(capsys, "disturbance (SMC)", r.summary)
    pulse = r.result.meta["pulse"]
    assert pulse["end_s"] - pulse["start_s"] == pytest.approx(0.2)
    assert pulse["joint"] == "knee" and pulse["torque"] == pytest.approx(5.0)  # leg preset
    res = r.result
    # the pulse, as the logged motion shows it: 5 N m on the knee for 0.2 s, nothing else
    t, tau = external_torque(robot, res)
    on = np.abs(tau[:, 1]) > 2.5
    assert t[on][-1] - t[on][0] == pytest.approx(0.2, abs=2.5e-3)
    assert np.all(on[np.flatnonzero(on)[0]:np.flatnonzero(on)[-1] + 1])  # one pulse
    inner = tau[on][1:-1]                  # the edges' ticks hold part of the pulse
    np.testing.assert_allclose(inner[:, 1], 5.0, atol=0.05)
    assert np.max(np.abs(inner[:, [0, 2]])) < 0.05
    off = (t < t[on][0] - 2e-3) | (t > t[on][-1] + 2e-3)
    assert np.max(np.abs(tau[off])) < 0.05
    assert robot.joint_names[1] == "knee"
    late = res.t >= pulse["end_s"] + 0.3
    assert np.sqrt(np.mean((res.theta - res.theta_d)[late] ** 2)) <= 0.5 * DEG


@pytest.mark.slow
def test_noisy_encoders_still_track(robot, capsys):
    (r,) = run(robot, "noise", duration=1.0)
    show(capsys, "noise (SMC)", r.summary)
    res = r.result
    step = 2 * math.pi / 4096
    np.testing.assert_allclose(res.q_meas / step, np.rint(res.q_meas / step), atol=1e-6)
    # half a count of Gaussian noise, then the count: an error of sqrt(1/4 + 1/12) counts
    counts = (res.q_meas - res.q) / step
    assert np.std(counts) == pytest.approx(math.sqrt(0.25 + 1.0 / 12.0), rel=0.05)
    assert abs(np.mean(counts)) < 0.05
    assert np.std(res.T_meas - res.T) == pytest.approx(0.5, rel=0.05)   # 0.5 N of noise
    assert abs(np.mean(res.T_meas - res.T)) < 0.05                     # and no bias
    assert r.summary["rms_error_theta_rad"] <= 0.5 * DEG


@pytest.mark.slow
def test_switching_variants_chatter_differently(robot, capsys):
    # docs/paper_corrections.md item 8: sign() chatters in a sampled loop; the boundary
    # layer does not.
    chat = {}
    for sw in ("sat", "sign"):
        (r,) = run(robot, "nominal", duration=1.0, switching=sw)
        chat[sw] = r.summary["chattering_nm_per_s"]
    with capsys.disabled():
        print(f"\nchattering (total variation of tau) [N m/s]: sat {chat['sat']:.1f}, "
              f"sign {chat['sign']:.1f}")
    assert chat["sat"] < 0.5 * chat["sign"]


@pytest.mark.slow
def test_stretch_compensation_on_the_leg(robot, capsys):
    out = {}
    for comp in (True, False):
        (r,) = run(robot, "nominal", duration=2.5, stretch_compensation=comp)
        out[comp] = r.summary
    with capsys.disabled():
        print(f"\nleg RMS joint error: stretch compensation on "
              f"{out[True]['rms_error_theta_rad']:.2e} rad, off "
              f"{out[False]['rms_error_theta_rad']:.2e} rad; slack ticks on "
              f"{out[True]['slack_events']}, off {out[False]['slack_events']}")
    assert out[True]["rms_error_theta_rad"] < out[False]["rms_error_theta_rad"]


def test_paper_law_diverges_on_the_leg(robot):
    traj = gait_trajectory(robot)
    ref = build_reference(robot, traj, np.arange(301) * 1e-3)
    res = {}
    for law in ("corrected", "paper"):
        ctrl = SlidingModeController(robot, ref, law=law)
        plant = Plant(robot)
        q0, dq0, _ = ctrl.desired(0)
        x0 = plant.pack(ref.theta[0], ref.dtheta[0], q0 + 0.02, dq0)
        res[law] = simulate(robot, ref, ctrl, plant, duration=0.3, x0=x0)
    good = np.max(np.abs(res["corrected"].q - res["corrected"].q_d), axis=1)
    bad = np.max(np.abs(res["paper"].q - res["paper"].q_d), axis=1)
    assert good[-1] < 2e-3
    assert bad[-1] > 0.1 and np.max(np.abs(res["paper"].tau)) == pytest.approx(10.0)


# --------------------------------------------------------------------------------------
# outputs and bad input
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_write_outputs(robot, tmp_path):
    (r,) = run(robot, "nominal", duration=0.2)
    assert set(FIELDS) <= set(r.result.arrays)  # the leg sets end_effector: ee is there
    paths = write_outputs(tmp_path / "out", r.result, r.summary, csv_every=1)
    summary = json.loads(paths["summary"].read_text())
    assert list(summary) == [k for k in SUMMARY_KEYS if k in summary]   # in METRICS' order
    assert set(SUMMARY_KEYS) - CONDITIONAL_KEYS <= set(summary)
    assert {"reentries", "ee_rms_error_m"} <= set(summary)    # smc-reentry, end effector
    back = Result.load(paths["h5"])
    np.testing.assert_array_equal(back.theta, r.result.theta)
    assert back.meta["scenario"] == "nominal"
    assert back.meta["joint_names"] == ["hip", "knee", "ankle"]
    assert back.meta["controller"]["name"] == "smc-reentry"
    header = paths["csv"].read_text().splitlines()[0]
    assert "theta_hip[rad]" in header and f"T_{robot.cable_names[0]}[N]" in header
    assert r.result.t[-1] == pytest.approx(0.2)
    assert r.result.attach.shape == (201, robot.n_cables, 3)


def test_bad_input_names_the_key(robot):
    with pytest.raises(ConfigError) as ei:
        merge_options(robot, "nominall")
    assert ei.value.key == "--scenario" and ei.value.value == "nominall"
    with pytest.raises(ConfigError) as ei:
        merge_options(robot, "nominal", {"duration": -1.0})
    assert ei.value.key == "--duration"
    with pytest.raises(ConfigError) as ei:
        merge_options(robot, "nominal", {"gains": {"lambda": [50.0, 50.0]}})
    assert ei.value.key == "--lambda"
    with pytest.raises(ConfigError) as ei:
        merge_options(robot, "nominal", {"controller": "lqr"})
    assert ei.value.key == "--controller"
    with pytest.raises(ConfigError) as ei:  # a gain of the other controller
        merge_options(robot, "nominal", {"controller": "pd", "gains": {"lambda": 5.0}})
    assert ei.value.key == "--lambda"


@pytest.mark.parametrize("section,raw,key", [
    ("controller", {"lambda": [50.0, 50.0]}, "controller.lambda"),
    ("controller", {"K": -1.0}, "controller.K"),
    ("controller", {"type": "mpc"}, "controller.type"),
    ("simulation", {"dt_plant": 0.0}, "simulation.dt_plant"),
    ("simulation", {"encoder": {"resolution": -4}}, "simulation.encoder.resolution"),
    ("simulation", {"steps": 3}, "simulation.steps"),
])
def test_bad_yaml_sections_name_the_key(section, raw, key, tmp_path):
    base = load_yaml(default_cables())
    base[section] = raw
    file = tmp_path / "cables.yaml"
    with pytest.raises(ConfigError) as ei:  # refused where the file is read
        CableRobot.from_config(parse_config(base, file, base=default_cables().parent))
    assert ei.value.key == key
    assert str(file) in str(ei.value)


@pytest.mark.slow
def test_mass_mismatch_scales_the_plants_inertia(robot):
    """The two runs' plants are the nominal model with every mass and inertia scaled: the
    logged motion satisfies W T = f (M ddtheta + h) of the nominal M, h, with f = 1.2 and
    0.8, found by least squares (1.0 for the nominal preset)."""
    runs = run(robot, "mass-mismatch", duration=0.1) + run(robot, "nominal", duration=0.1)
    assert [r.label for r in runs] == ["mass+20%", "mass-20%", "nominal"]
    for r, f in zip(runs, (1.2, 0.8, 1.0), strict=True):
        res = r.result
        dd = np.diff(res.dtheta, axis=0) / np.diff(res.t)[:, None]
        th, dth, T = (0.5 * (a[1:] + a[:-1]) for a in (res.theta, res.dtheta, res.T))
        U = np.concatenate([robot.structure_matrix(a) @ c for a, c in zip(th, T, strict=True)])
        inertial = np.concatenate([robot.mass_matrix(a) @ d + robot.nonlinear_effects(a, b)
                                   for a, b, d in zip(th, dth, dd, strict=True)])
        assert U @ inertial / (inertial @ inertial) == pytest.approx(f, rel=1e-3), r.label
    # the controller keeps the nominal model: its first command is the same in all three
    np.testing.assert_allclose(runs[0].result.tau[0], runs[2].result.tau[0], rtol=1e-12)
    np.testing.assert_allclose(runs[1].result.tau[0], runs[2].result.tau[0], rtol=1e-12)


def test_passive_unknown_preset_hides_the_passive_moments():
    """``passive-unknown`` is the nominal task with a planner and controller that do not
    know the passive joint moments; every other preset keeps them known."""
    assert not SCENARIOS["passive-unknown"].passive_known
    assert all(sc.passive_known for name, sc in SCENARIOS.items() if name != "passive-unknown")
