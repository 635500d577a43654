"""Our plant step against MuJoCo's ``mj_step`` on the same model, side by side.

Prints one JSON object: the median time of one :class:`~mbcdr_pin.sim.plant.Plant` step
(velocity Verlet, 0.5 ms, with the kernel that ``Plant`` picks by itself, and with each
kernel by name) and of one ``mujoco.mj_step`` at the same step, and their ratio
(target: ours within 3x of MuJoCo's). Needs the ``bench`` extra (``pip install -e
".[bench]"``, which ``make bench`` installs).

The MuJoCo model is written as MJCF from our robot (:func:`mjcf`), so that both simulate
the same chain:

* one body per driven joint, at the joint's placement, with the link's mass, centre of
  mass and inertia as Pinocchio holds them (locked joints already merged), a hinge (or a
  slide) on the joint's axis, no joint limits, no contacts;
* one site per cable attachment B_j (in the body of the cable's link) and one per anchor;
* each cable a spatial tendon from the anchor to B_j with the cable's stiffness and
  damping, one-way through MuJoCo's spring dead band ``springlength="0 L0"``: no spring
  force while the tendon is shorter than its rest length L0 (slack), k (L - L0) beyond;
* each winch a body at the anchor that slides along the cable's direction at the start
  posture, carrying the anchor site: its travel s stands for -r q (a payed-out winch moves
  the anchor towards the link), its mass is the winch's reflected inertia I_m / r^2, its
  damping F_v / r^2, gravity compensated (a winch feels no gravity), and a motor on it
  holds the start tension.

Differences that remain, all in MuJoCo's favour or neutral for the cost: MuJoCo's tendon
damper also acts on a slack cable, and its winch has no Coulomb friction (ours has the
smoothed F_s tanh(dq / v_s)); the sliding anchor changes the length by s (e . u) instead of
exactly -r q, equal at the start posture. MuJoCo integrates with its default
semi-implicit Euler, ours with velocity Verlet; both evaluate the dynamics once per step.

Before timing, the two models are compared at the start posture: M, the gravity torque,
the tendon lengths against rho(theta), the tendon moment arms against -J_c, and the
accelerations of the chain and of the winches for a state with taut cables and moving
joints (Coulomb friction off in our plant for that check). A disagreement beyond 1e-8
stops the benchmark without a ratio.

Machines are shared and noisy: the two are timed in alternation in one process, in
blocks of 200 steps; the ratio is the median of the per-round ratios, and the ratio of
the fastest blocks (the least disturbed) is printed beside it, with the load average.

The whole loop beside ``mj_step``: the default run (``mbcdr run`` on the defaults: the
``nominal`` scenario with its sensors, the default controller, the supervisor, the
recorder streaming to a result file) is run :data:`LOOP_ROUNDS` times, each between two
series of ``mj_step`` blocks; ``loop_us_per_plant_step`` is the loop's wall time over its
plant steps (two per control tick), ``ratio_loop_over_mujoco`` the median of the rounds'
ratios to the ``mj_step`` around them (target: 5), ``ratio_loop_over_mujoco_fastest``
the fastest round's over the fastest block, and ``loop_split_us_median`` that round's
in-loop split (the summary's). The wall time counts the ticks during which a shared
machine ran another process; ``ratio_loop_median_over_mujoco`` holds the median tick
(``loop_us_per_plant_step_median``) beside the median ``mj_step`` instead.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from statistics import median

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
import problems  # noqa: E402

from mbcdr_pin.sim.plant import KERNELS, Plant, static_pretension  # noqa: E402

try:
    import mujoco
except ImportError:  # pragma: no cover - the bench extra is missing
    sys.exit('bench_plant_vs_mujoco: needs MuJoCo: pip install -e ".[bench]" (or make bench)')

DT = 5e-4                    # [s], the plant's default step
STEPS = 200                  # steps per timed block (0.1 s of motion)
ROUNDS = 31                  # blocks per contender, in alternation
TOL = 1e-8                   # agreement of the two models (relative)
DTHETA0 = np.array([0.6, -0.8, 0.5])   # [rad/s] joint rates at the start: the leg moves
LOOP_ROUNDS = 3              # whole default loops, each between series of mj_step blocks
LOOP_MJ_BLOCKS = 11          # mj_step blocks before and after each loop


from _mjcf import joint_axis as _joint_axis  # noqa: E402
from _mjcf import vec as _vec  # noqa: E402
from _timing import dumps, take_markdown_option  # noqa: E402  (benchmarks/ is on sys.path)


def mjcf(robot, theta0: np.ndarray, T0: np.ndarray, plant: Plant) -> tuple[str, np.ndarray]:
    """The MJCF of ``robot`` with its cables and winches (module docs), the winches'
    motor forces that hold the tensions T0 [N] at theta0, and the slide directions."""
    model = robot.model
    m = robot.n_cables
    rho = robot.cable_lengths(theta0)
    B0 = robot.attachment_points(theta0)
    e = (robot.anchors - B0) / rho[:, None]     # from B_j towards the anchor
    lines = ["<mujoco model='mbcdr_vs_mujoco'>",
             f"  <option timestep='{DT}' gravity='{_vec(model.gravity.linear)}'>",
             "    <flag contact='disable'/>",
             "  </option>",
             "  <compiler angle='radian' autolimits='false'/>",
             "  <worldbody>"]
    children: dict[int, list[int]] = {}
    for i in range(1, model.njoints):
        children.setdefault(model.parents[i], []).append(i)

    def body(i: int, indent: str) -> None:
        pl = model.jointPlacements[i]
        q = pin.Quaternion(pl.rotation)
        Y = model.inertias[i]
        I3 = Y.inertia
        full = [I3[0, 0], I3[1, 1], I3[2, 2], I3[0, 1], I3[0, 2], I3[1, 2]]
        kind, axis = _joint_axis(model, i)
        name = model.names[i]
        lines.append(f"{indent}<body name='{name}' pos='{_vec(pl.translation)}' "
                     f"quat='{q.w:.17g} {q.x:.17g} {q.y:.17g} {q.z:.17g}'>")
        lines.append(f"{indent}  <inertial pos='{_vec(Y.lever)}' mass='{Y.mass:.17g}' "
                     f"fullinertia='{_vec(full)}'/>")
        lines.append(f"{indent}  <joint name='{name}' type='{kind}' axis='{_vec(axis)}' "
                     "limited='false' damping='0'/>")
        for j in range(m):
            if int(robot.cable_joints[j]) == i:
                fr = model.frames[robot.cable_frames[j]]
                lines.append(f"{indent}  <site name='B{j}' pos='{_vec(fr.placement.translation)}' "
                             "size='0.005'/>")
        for c in children.get(i, []):
            body(c, indent + "  ")
        lines.append(f"{indent}</body>")

    for c in children.get(0, []):
        body(c, "    ")
    inertia, r = plant.inertia, plant.r
    for j in range(m):
        mass = inertia[j] / r[j] ** 2
        lines += [f"    <body name='winch{j}' pos='{_vec(robot.anchors[j])}' gravcomp='1'>",
                  f"      <inertial pos='0 0 0' mass='{mass:.17g}' diaginertia='1e-6 1e-6 1e-6'/>",
                  f"      <joint name='winch{j}' type='slide' axis='{_vec(e[j])}' limited='false' "
                  f"damping='{plant.viscous[j] / r[j] ** 2:.17g}'/>",
                  f"      <site name='A{j}' pos='0 0 0' size='0.005'/>",
                  "    </body>"]
    lines.append("  </worldbody>")
    lines.append("  <tendon>")
    for j in range(m):
        L0 = rho[j] - T0[j] / plant.k[j]
        lines += [f"    <spatial name='cable{j}' stiffness='{plant.k[j]:.17g}' "
                  f"damping='{plant.c[j]:.17g}' springlength='0 {L0:.17g}'>",
                  f"      <site site='A{j}'/>", f"      <site site='B{j}'/>",
                  "    </spatial>"]
    lines.append("  </tendon>")
    lines.append("  <actuator>")
    for j in range(m):
        lines.append(f"    <motor name='motor{j}' joint='winch{j}' gear='1' ctrllimited='false'/>")
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines), np.asarray(T0, float).copy()


def _check_agreement(robot, mjm, mjd, plant_nc: Plant, theta0, q0, T0, motor) -> dict:
    """The two models at the start posture (module docs); raises SystemExit on a
    disagreement."""
    n, m = robot.n_dof, robot.n_cables
    mjd.qpos[:] = 0.0
    mjd.qvel[:] = 0.0
    mjd.qpos[:n] = theta0
    mjd.ctrl[:] = motor
    mujoco.mj_forward(mjm, mjd)
    M = np.zeros((mjm.nv, mjm.nv))
    mujoco.mj_fullM(mjm, mjd, M)
    out = {}

    def agree(name: str, ours: np.ndarray, theirs: np.ndarray) -> None:
        scale = max(1.0, float(np.max(np.abs(ours))))
        err = float(np.max(np.abs(ours - theirs))) / scale
        out[name] = err
        if not err <= TOL:
            raise SystemExit(f"bench_plant_vs_mujoco: the models disagree on {name} "
                             f"(relative {err:.2e} > {TOL:g}); no ratio reported")

    agree("mass_matrix", robot.mass_matrix(theta0), M[:n, :n])
    agree("gravity_torque", robot.gravity_torque(theta0), mjd.qfrc_bias[:n])
    agree("cable_lengths", robot.cable_lengths(theta0), mjd.ten_length[:m])
    moment = np.zeros((m, mjm.nv))                         # dL/dqpos
    if mjd.ten_J.size == m * mjm.nv:
        moment[:] = np.asarray(mjd.ten_J).reshape(m, mjm.nv)
    else:                                                  # sparse (MuJoCo >= 3.3)
        mujoco.mju_sparse2dense(moment, mjd.ten_J, mjm.ten_J_rownnz, mjm.ten_J_rowadr,
                                mjm.ten_J_colind)
    agree("cable_jacobian", robot.cable_jacobian(theta0), -moment[:, :n])
    # accelerations with taut cables, moving joints and moving winches
    dth = DTHETA0
    dq = np.array([0.4, -0.3, 0.2, -0.1])          # [rad/s]
    x = plant_nc.pack(theta0, dth, q0, dq)
    dx = plant_nc.derivative(x, tau=-plant_nc.r * T0)
    T = plant_nc.tensions(x)
    if not np.all(T > 0):
        raise SystemExit("bench_plant_vs_mujoco: the check state has a slack cable")
    mjd.qvel[:n] = dth
    mjd.qvel[n:] = -plant_nc.r * dq
    # our plant's passive joint moments (the leg's elastic moments), applied to MuJoCo's
    # joints for this check; the timed MuJoCo model runs without them
    mjd.qfrc_applied[:n] = robot.passive.torque(theta0, dth)
    mujoco.mj_forward(mjm, mjd)
    mjd.qfrc_applied[:] = 0.0
    agree("joint_accelerations", dx[n:2 * n], mjd.qacc[:n])
    agree("winch_accelerations", -plant_nc.r * dx[2 * n + m:], mjd.qacc[n:])
    return out


def _block(fn, steps: int) -> float:
    t0 = time.perf_counter_ns()
    for _ in range(steps):
        fn()
    return (time.perf_counter_ns() - t0) / steps / 1e3


def _whole_loop(robot, reset_mj, mj_step) -> dict:
    """The default run's loop per plant step beside mj_step (module docs)."""
    import tempfile

    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import plan_scenario, run_planned

    (planned,) = plan_scenario(robot, merge_options(robot, "nominal"))
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        run_planned(planned, Path(tmp) / "warm.h5")          # compiles the kernels
        for r in range(LOOP_ROUNDS):
            reset_mj()
            mj = [_block(mj_step, STEPS) for _ in range(LOOP_MJ_BLOCKS)]
            meta = run_planned(planned, Path(tmp) / f"run{r}.h5").result.meta
            reset_mj()
            mj += [_block(mj_step, STEPS) for _ in range(LOOP_MJ_BLOCKS)]
            per_step = meta.get("loop_us_per_plant_step") or (     # a record without it
                meta.wall_time_s * 1e6 / (round(meta.duration / meta.dt_control + 1)
                                          * round(meta.dt_control / meta.dt_plant)))
            rounds.append((float(per_step), median(mj), min(mj),
                           dict(meta.get("loop_split_us_median") or {}),
                           float(meta.realtime_factor),
                           meta.get("loop_us_per_plant_step_median")))
    best = min(rounds, key=lambda r: r[0])
    return {
        "loop_us_per_plant_step": median(r[0] for r in rounds),
        "loop_mj_step_us": median(r[1] for r in rounds),
        "ratio_loop_over_mujoco": median(r[0] / r[1] for r in rounds),
        "ratio_loop_over_mujoco_fastest": round(best[0] / min(r[2] for r in rounds), 3),
        "ratio_loop_over_mujoco_by_round": [round(r[0] / r[1], 3) for r in rounds],
        "loop_split_us_median": {k: None if v is None else round(v, 3)
                                 for k, v in best[3].items()},
        # the median tick (a shared machine's preempted ticks left out) beside mj_step
        "loop_us_per_plant_step_median": None if best[5] is None else
        median(r[5] for r in rounds),
        "ratio_loop_median_over_mujoco": None if best[5] is None else
        median(r[5] / r[1] for r in rounds),
        "loop_realtime_factor": median(r[4] for r in rounds),
    }


def main() -> None:
    robot = problems.leg_robot()
    ref = problems.leg_reference(np.array([0.0]), robot)
    theta0 = np.asarray(ref.theta[0], float)
    q0, T0, status = static_pretension(robot, theta0)
    if status != "optimal":
        raise SystemExit(f"bench_plant_vs_mujoco: no pretension at the start ({status})")
    check_plant = Plant(robot, coulomb=0.0, kernel="reference")
    xml, motor = mjcf(robot, theta0, T0, check_plant)
    mjm = mujoco.MjModel.from_xml_string(xml)
    mjd = mujoco.MjData(mjm)
    agreement = _check_agreement(robot, mjm, mjd, check_plant, theta0, q0, T0, motor)

    n = robot.n_dof
    plants = {"auto": Plant(robot, dt=DT)}
    for name in KERNELS:
        try:
            plants[name] = Plant(robot, dt=DT, kernel=name)
        except Exception as exc:  # noqa: BLE001 - a kernel that is not available here
            print(f"note: kernel {name}: {exc}", file=sys.stderr)
    x0 = plants["auto"].pack(theta0, DTHETA0, q0, np.zeros(robot.n_cables))

    def reset_ours(p: Plant) -> None:
        p.reset(x0, tau=-p.r * T0)

    def reset_mj() -> None:
        mujoco.mj_resetData(mjm, mjd)
        mjd.qpos[:n] = theta0
        mjd.qvel[:n] = DTHETA0
        mjd.ctrl[:] = motor

    def mj_step() -> None:
        mujoco.mj_step(mjm, mjd)

    for p in plants.values():          # warm up (the first call compiles a kernel)
        reset_ours(p)
        _block(p.step, 50)
    reset_mj()
    _block(mj_step, 50)
    times: dict[str, list[float]] = {name: [] for name in plants}
    times["mujoco"] = []
    ratios: dict[str, list[float]] = {name: [] for name in plants}
    for _ in range(ROUNDS):
        reset_mj()
        t_mj = _block(mj_step, STEPS)
        times["mujoco"].append(t_mj)
        for name, p in plants.items():
            reset_ours(p)
            t = _block(p.step, STEPS)
            times[name].append(t)
            ratios[name].append(t / t_mj)
    finite = all(np.all(np.isfinite(p.x)) for p in plants.values()) and \
        bool(np.all(np.isfinite(mjd.qpos)))
    loop = _whole_loop(robot, reset_mj, mj_step)
    result = {
        "robot": f"default leg ({robot.n_dof} DOF, {robot.n_cables} cables and winches)",
        "dt_s": f"{DT:g}",
        "steps_per_block": STEPS,
        "rounds": ROUNDS,
        "plant_kernel": plants["auto"].kernel,
        "plant_step_us": median(times["auto"]),
        "plant_step_us_by_kernel": {name: round(median(times[name]), 3) for name in plants
                                    if name != "auto"},
        "mujoco_mj_step_us": median(times["mujoco"]),
        "ratio_ours_over_mujoco": median(ratios["auto"]),
        # the least disturbed blocks: on a loaded machine, the closest to the cost itself
        "fastest_block_us": {name: round(min(v), 3) for name, v in times.items()},
        "ratio_of_fastest_blocks": round(min(times["auto"]) / min(times["mujoco"]), 3),
        "ratio_by_kernel": {name: round(median(ratios[name]), 3) for name in plants
                            if name != "auto"},
        "target_ratio": 3.0,
        **loop,
        "target_ratio_loop": 5.0,
        "mujoco_version": mujoco.__version__,
        "mujoco_model": "MJCF from our robot: hinge chain, sites, spatial tendons with "
                        "springlength dead band (one-way), sliding-anchor winches with motors",
        "agreement_relative": {k: float(f"{v:.2e}") for k, v in agreement.items()},
        "states_finite": finite,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    print(dumps({k: (round(v, 3) if isinstance(v, float) else v)
                      for k, v in result.items()}, indent=1))


if __name__ == "__main__":
    take_markdown_option()
    main()
