"""The generic model suite: the toolkit on models that are not the leg.

Seven models in ``tests/models/`` (``README.md`` there lists them): a 1-DOF pendulum on
3 cables, a 2-link arm on 6 cables, a prismatic joint carrying a revolute one, a 4-DOF
leg with hip abduction (not planar), a y-up arm with gravity -y, a 5-joint arm with 3
locked joints, and CASPR's light 2R planar arm. Each model's ``expect.json`` holds values
derived without the package (closed forms, or an independent numpy forward
kinematics). Every model is checked and run from the command line, with its default
task (the excursion) and with a trajectory file; the outcome is exit 0 or 1 by
feasibility, never a traceback.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from problems import MODELS, generic_robot

from mbcdr_pin import CableRobot
from mbcdr_pin.cli import main
from mbcdr_pin.config import load_yaml
from mbcdr_pin.plan.excursion import excursion_trajectory
from mbcdr_pin.plan.reference import sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.plan.trajectory_io import save_joint_csv
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.sim.loop import simulate
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.plant import Plant
from mbcdr_pin.sim.scenarios import make_controller, run_scenario

WITH_EXPECTATIONS = ("pendulum_3c", "arm2_6c", "prismatic_revolute", "leg4_abduction",
                     "arm_yup", "arm5_locked3", "arm2_routed")
ALL = (*WITH_EXPECTATIONS, "planar_2r")
TABLE: dict[str, dict] = {}


def robot(name: str) -> CableRobot:
    return generic_robot(name)


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


# --------------------------------------------------------------------------------------
# The model against independent expectations
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", WITH_EXPECTATIONS)
def test_model_matches_independent_expectations(name):
    exp = json.loads((MODELS / f"{name}.expect.json").read_text())
    r = robot(name)
    tol = float(exp["tolerance"])
    assert r.n_dof == exp["n"] and r.n_cables == exp["m"]
    assert r.full_model.frames[1].name == exp["base_link"]
    np.testing.assert_allclose(r.model.gravity.linear, exp["gravity"], atol=1e-15)
    for cfg in exp["configurations"]:
        th = np.array(cfg["theta"], float)
        np.testing.assert_allclose(r.mass_matrix(th), cfg["mass_matrix"], atol=tol)
        np.testing.assert_allclose(r.gravity_torque(th), cfg["gravity_torque"], atol=tol)
        rho, J = r.cable_lengths(th), r.cable_jacobian(th)
        for j, cname in enumerate(r.cable_names):
            assert rho[j] == pytest.approx(cfg["cables"][cname]["rho"], abs=tol)
            np.testing.assert_allclose(J[j], cfg["cables"][cname]["J_c"], atol=tol)


@pytest.mark.parametrize("name", ALL)
def test_cable_jacobian_is_minus_the_gradient_of_the_lengths(name):
    r = robot(name)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(5):
        th = r.lower + (r.upper - r.lower) * (0.1 + 0.8 * rng.random(r.n_dof))
        fd = np.column_stack([-(r.cable_lengths(th + h * e) - r.cable_lengths(th - h * e))
                              / (2 * h) for e in np.eye(r.n_dof)])
        np.testing.assert_allclose(r.cable_jacobian(th), fd, atol=1e-7)


def test_along_ends_at_the_next_joint_even_when_it_is_locked():
    # arm5_locked3: l1's distal joint j2 is locked; its segment still ends at j2's origin
    r = robot("arm5_locked3")
    exp = json.loads((MODELS / "arm5_locked3.urdf").with_suffix(".expect.json").read_text())
    assert exp["locked"]  # j2, j4, j5 locked
    np.testing.assert_allclose(r.distal_point("l1"), [0.0, 0.0, -0.3], atol=1e-12)
    np.testing.assert_allclose(r.distal_point("l3"), [0.0, 0.0, -0.3], atol=1e-12)


# --------------------------------------------------------------------------------------
# check and run from the command line, with and without a trajectory
# --------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_check_and_run_with_the_default_task(name, tmp_path, capsys):
    code, out, err = run_cli(capsys, "check", "--cables", MODELS / f"{name}.yaml", "--dt",
                             "0.02")
    assert code == 0, err
    assert "default excursion" in out and "FEASIBLE" in out
    code, out, err = run_cli(capsys, "run", "--cables", MODELS / f"{name}.yaml", "--duration",
                             "2.5", "--quiet", "--no-figures", "--no-playback", "--out",
                             tmp_path / "out")
    assert code == 0, err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["slack_events"] == 0 and s["infeasible_ticks"] == 0 and not s["diverged"]
    # 1e-4: a default controller that rings over part of the task (leg4_abduction's
    # joint loop did, at 60 Hz, with 9.6e-4 rad RMS) fails; every model tracks well inside it
    assert s["rms_error_theta_rad"] < 1e-4
    assert s["reentries"] == 0      # no disturbance: the tracking never re-plans
    r = robot(name)
    TABLE[name] = {"n": r.n_dof, "m": r.n_cables, "check": "FEASIBLE",
                   "rms_theta": s["rms_error_theta_rad"], "slack": s["slack_events"]}


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_check_and_run_with_a_trajectory_file(name, tmp_path, capsys):
    # the excursion written as a joint CSV whose times start at 10 s: rebased to 0
    r = robot(name)
    traj = excursion_trajectory(r, 0.15, 2.0).shifted(10.0)
    csv = save_joint_csv(tmp_path / "motion.csv", traj)
    code, out, err = run_cli(capsys, "check", "--cables", MODELS / f"{name}.yaml",
                             "--trajectory", csv, "--dt", "0.02")
    assert code == 0, err
    assert "rebased" in out
    code, out, err = run_cli(capsys, "run", "--cables", MODELS / f"{name}.yaml",
                             "--trajectory", csv, "--duration", "1.0", "--quiet",
                             "--no-figures", "--no-playback", "--out", tmp_path / "out")
    assert code == 0, err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["slack_events"] == 0 and s["rms_error_theta_rad"] < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_convergence_scenario_on_any_model(name, tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", "--cables", MODELS / f"{name}.yaml", "--scenario",
                             "convergence", "--quiet", "--no-figures", "--no-playback",
                             "--out", tmp_path / "out")
    assert code == 0, err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["convergence_time_s"] is not None
    assert s["slack_events_after_convergence"] == 0
    TABLE.setdefault(name, {})["convergence_s"] = s["convergence_time_s"]
    TABLE[name]["convergence_slack"] = s["slack_events"]


@pytest.mark.slow
def test_an_infeasible_layout_is_exit_1_and_a_refused_run(tmp_path, capsys):
    raw = load_yaml(MODELS / "arm2_6c.yaml")
    raw["robot"] = str(MODELS / "arm2_6c.urdf")
    for c in raw["cables"]:
        c["bounds"]["t_max"] = 12.0  # too narrow a box for the arm's weight
    bad = tmp_path / "narrow.yaml"
    bad.write_text(yaml.safe_dump(raw))
    code, out, err = run_cli(capsys, "check", "--cables", bad, "--dt", "0.05")
    assert code == 1 and "NOT FEASIBLE" in out and err.count("\n") == 1
    code, out, err = run_cli(capsys, "run", "--cables", bad, "--quiet", "--out",
                             tmp_path / "o")
    assert code == 2 and "not tensionable" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()  # refused before any work


# --------------------------------------------------------------------------------------
# The light arm: default gains from the model, and a plant step that resolves it
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_light_arm_tracks_with_the_model_gains(capsys):
    arm = robot("planar_2r")  # CASPR's 2R planar arm: two 0.1 kg links, 5e4 N/m cables
    out = {}
    for scenario in ("nominal", "convergence"):
        (run,) = run_scenario(arm, merge_options(arm, scenario, {"duration": 2.5}))
        out[scenario] = summarize(run.result)
    with capsys.disabled():
        print("\nlight arm, model gains: " + ", ".join(
            f"{k} {v['slack_events']} slack ticks, RMS {v['rms_error_theta_rad']:.2e} rad"
            for k, v in out.items()))
    for s in out.values():
        assert s["slack_events"] == 0 and s["infeasible_ticks"] == 0
        assert s["rms_error_theta_rad"] < 1e-4


@pytest.mark.slow
def test_caspr_inertia_needs_a_shorter_plant_step(tmp_path, capsys):
    # CASPR's literal inertia (about 0 on the joint axis): the limb rings at ~270 Hz on its
    # damped cables, which velocity Verlet at 0.5 ms does not resolve.
    name = "planar_2r_caspr_inertia"
    arm = robot(name)
    # 1. simulated at 0.5 ms anyway (through the Python API, no pre-run check), the plant
    #    is unstable: the same run that the command line refuses would be wrong
    opts = merge_options(arm, "nominal", {"duration": 1.0})
    task = task_trajectory(arm)
    ref = sampled_reference(arm, task.trajectory, 1001, 1e-3)
    bad = summarize(simulate(arm, ref, make_controller(arm, ref, opts), Plant(arm, dt=5e-4),
                             duration=1.0))
    assert bad["slack_events"] > 0 or bad["diverged"]
    good = summarize(simulate(arm, ref, make_controller(arm, ref, opts), Plant(arm, dt=2.5e-4),
                              duration=1.0))
    assert good["slack_events"] == 0 and not good["diverged"]
    # 2. an explicit 0.5 ms step is refused, naming the largest stable one
    raw = load_yaml(MODELS / f"{name}.yaml")
    raw["robot"] = str(MODELS / f"{name}.urdf")
    raw["simulation"] = {"dt_plant": 5e-4}
    explicit = tmp_path / "explicit.yaml"
    explicit.write_text(yaml.safe_dump(raw))
    code, _, err = run_cli(capsys, "run", "--cables", explicit, "--quiet", "--out",
                           tmp_path / "o1")
    assert code == 2 and "dt_plant" in err and err.count("\n") == 1
    # 3. with the default step the run picks a stable one and says so
    code, out, err = run_cli(capsys, "run", "--cables", MODELS / f"{name}.yaml", "--duration",
                             "1.0", "--quiet", "--no-figures", "--no-playback", "--out",
                             tmp_path / "o2")
    assert code == 0, err
    assert "using dt_plant" in out
    s = json.loads((tmp_path / "o2" / "summary.json").read_text())
    assert s["slack_events"] == 0


def test_print_the_suite_table(capsys):
    """The generic suite's table, for the release note (runs last in this module)."""
    if not TABLE:
        pytest.skip("run with the whole module")
    lines = [f"{'model':20s} {'n':>2s} {'m':>2s} {'check':>9s} {'RMS theta':>10s} "
             f"{'slack':>5s} {'conv [s]':>8s} {'conv slack':>10s}"]
    for name, row in TABLE.items():
        lines.append(f"{name:20s} {row.get('n', ''):>2} {row.get('m', ''):>2} "
                     f"{row.get('check', ''):>9s} {row.get('rms_theta', math.nan):10.2e} "
                     f"{row.get('slack', ''):>5} {row.get('convergence_s', math.nan):8.3f} "
                     f"{row.get('convergence_slack', ''):>10}")
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    assert all(row.get("slack", 0) == 0 for row in TABLE.values())

