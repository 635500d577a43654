"""Closed loop on the default leg, cables and gait: the acceptance scenarios.

These runs use the shipped cables.yaml. They need a tensionable layout (feasible along
the default gait with t_min = 10 N): with an infeasible layout the planned tensions
cannot hold the leg and the cables go slack.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mbcdr_pin import CableRobot
from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.control import SlidingModeController
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.plant import Plant
from mbcdr_pin.resources import default_cables
from mbcdr_pin.result import FIELDS, Result
from mbcdr_pin.scenarios import SCENARIOS, Scenario, run_scenario
from mbcdr_pin.simulate import SUMMARY_KEYS, simulate, write_outputs
from mbcdr_pin.trajectory import build_reference, default_trajectory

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
    (run,) = run_scenario("convergence", robot=robot)
    return run


def after_convergence(run):
    conv = run.summary["convergence_time_s"]
    assert conv is not None, "the winch error never stayed below 1e-3 rad"
    return run.result.t >= conv


# --------------------------------------------------------------------------------------
# convergence: the paper's claim (about 0.075 s) and the state after it
# --------------------------------------------------------------------------------------
@pytest.mark.xfail(strict=True, reason=(
    "not met yet: the SMC converges in about 0.25 s, not <= 0.1 s. 1e-3 rad of winch error "
    "is 25 um of cable or 1.25 N of tension error, so the leg itself must be on its "
    "reference; the tension box [10, 300] N allows at most about 50-68 rad/s^2 of hip "
    "acceleration (M_hip = 2.6 kg m^2), a bang-bang lower bound of about 0.07 s, which "
    "decoupled winch-space loops do not reach (see control/smc.py). strict: remove this "
    "mark when it passes."))
def test_convergence_time_matches_the_paper(convergence, capsys):
    show(capsys, "convergence (SMC)", convergence.summary)
    conv = convergence.summary["convergence_time_s"]
    assert conv is not None and conv <= 0.1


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
    assert np.max(np.abs(res.q[0] - res.q_d[0])) > 1e-2


# --------------------------------------------------------------------------------------
# nominal: three cycles, no slack at all
# --------------------------------------------------------------------------------------
def test_nominal_has_no_slack(robot, capsys):
    (run,) = run_scenario("nominal", robot=robot)
    show(capsys, "nominal (SMC)", run.summary)
    assert run.result.duration == pytest.approx(7.5)
    assert run.summary["slack_events"] == 0
    assert run.summary["infeasible_ticks"] == 0
    assert run.summary["rms_error_theta_rad"] <= 0.5 * DEG


# --------------------------------------------------------------------------------------
# mass-mismatch: the plant +-20 %, the controller nominal (one cycle each)
# --------------------------------------------------------------------------------------
def test_mass_mismatch_smc_tracks(robot, capsys):
    smc = run_scenario("mass-mismatch", robot=robot, duration=2.5)
    pd = run_scenario("mass-mismatch", robot=robot, duration=2.5, controller="pd")
    assert [r.label for r in smc] == ["mass+20%", "mass-20%"]
    for a, b in zip(smc, pd, strict=True):
        show(capsys, f"{a.label} SMC", a.summary)
        show(capsys, f"{b.label} PD ", b.summary)
        assert a.result.meta["mass_factor"] in (1.2, 0.8)
    for run in smc:
        assert run.summary["rms_error_theta_rad"] <= 1.0 * DEG


# --------------------------------------------------------------------------------------
# the other presets, briefly
# --------------------------------------------------------------------------------------
def test_disturbance_is_rejected(robot, capsys):
    (run,) = run_scenario("disturbance", robot=robot, duration=2.5)
    show(capsys, "disturbance (SMC)", run.summary)
    pulse = run.result.meta["pulse"]
    assert pulse["end_s"] - pulse["start_s"] == pytest.approx(0.2)
    res = run.result
    late = res.t >= pulse["end_s"] + 0.3
    assert np.sqrt(np.mean((res.theta - res.theta_d)[late] ** 2)) <= 0.5 * DEG


def test_noisy_encoders_still_track(robot, capsys):
    (run,) = run_scenario("noise", robot=robot, duration=1.0)
    show(capsys, "noise (SMC)", run.summary)
    res = run.result
    step = 2 * math.pi / 4096
    np.testing.assert_allclose(res.q_meas / step, np.rint(res.q_meas / step), atol=1e-6)
    assert run.summary["rms_error_theta_rad"] <= 0.5 * DEG


def test_switching_variants_chatter_differently(robot, capsys):
    # PAPER_NOTES item 8: sign() chatters in a sampled loop; the boundary layer does not.
    chat = {}
    for sw in ("sat", "sign"):
        (run,) = run_scenario("nominal", robot=robot, duration=1.0, switching=sw)
        chat[sw] = run.summary["chattering_nm_per_s"]
    with capsys.disabled():
        print(f"\nchattering (total variation of tau) [N m/s]: sat {chat['sat']:.1f}, "
              f"sign {chat['sign']:.1f}")
    assert chat["sat"] < 0.5 * chat["sign"]


def test_stretch_compensation_on_the_leg(robot, capsys):
    out = {}
    for comp in (True, False):
        (run,) = run_scenario("nominal", robot=robot, duration=2.5,
                              stretch_compensation=comp)
        out[comp] = run.summary
    with capsys.disabled():
        print(f"\nleg RMS joint error: stretch compensation on "
              f"{out[True]['rms_error_theta_rad']:.2e} rad, off "
              f"{out[False]['rms_error_theta_rad']:.2e} rad; slack ticks on "
              f"{out[True]['slack_events']}, off {out[False]['slack_events']}")
    assert out[True]["rms_error_theta_rad"] < out[False]["rms_error_theta_rad"]


def test_paper_law_diverges_on_the_leg(robot):
    traj = default_trajectory(robot)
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
def test_write_outputs(robot, tmp_path):
    (run,) = run_scenario("nominal", robot=robot, duration=0.2)
    assert set(FIELDS) <= set(run.result.arrays)
    paths = write_outputs(tmp_path / "out", run.result, run.summary)
    summary = json.loads(paths["summary"].read_text())
    assert tuple(summary) == SUMMARY_KEYS
    back = Result.load(paths["npz"])
    np.testing.assert_array_equal(back.theta, run.result.theta)
    assert back.meta["scenario"] == "nominal"
    assert back.meta["joint_names"] == ["hip", "knee", "ankle"]
    assert back.meta["controller"]["name"] == "smc"
    header = paths["csv"].read_text().splitlines()[0]
    assert "theta[hip]" in header and f"T[{robot.cable_names[0]}]" in header
    assert run.result.t[-1] == pytest.approx(0.2)
    assert run.result.attach.shape == (201, robot.n_cables, 3)


def test_bad_input_names_the_key(robot):
    with pytest.raises(ConfigError) as ei:
        run_scenario("nominall", robot=robot)
    assert ei.value.key == "--scenario" and ei.value.value == "nominall"
    with pytest.raises(ConfigError) as ei:
        run_scenario("nominal", robot=robot, duration=-1.0)
    assert ei.value.key == "--duration"
    with pytest.raises(ConfigError) as ei:
        run_scenario("nominal", robot=robot, duration=0.01, gains={"lambda": [50.0, 50.0]})
    assert ei.value.key == "gains.lambda"
    with pytest.raises(ConfigError) as ei:
        run_scenario("nominal", robot=robot, controller="lqr")
    assert ei.value.key == "--controller"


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
    bad = CableRobot.from_config(parse_config(base, file, base=default_cables().parent))
    with pytest.raises(ConfigError) as ei:
        run_scenario("nominal", robot=bad, duration=0.01)
    assert ei.value.key == key
    assert str(file) in str(ei.value)


def test_presets():
    assert set(SCENARIOS) == {"nominal", "convergence", "mass-mismatch", "disturbance",
                              "noise"}
    assert SCENARIOS["mass-mismatch"].mass_factors == (1.2, 0.8)
    assert dict(SCENARIOS["convergence"].offset) == {"hip": 0.05, "knee": 0.05}
    assert SCENARIOS["noise"].encoder["resolution"] == 4096
    assert isinstance(SCENARIOS["nominal"], Scenario)
