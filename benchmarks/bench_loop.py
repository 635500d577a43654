"""The closed loop's hot paths on the default leg: controller tick, plant step, real time.

Prints one JSON object:

* ``controller_tick_us_median``: one tick of the default controller (``smc-reentry``:
  the estimate from encoders and load cells, the joint feedback, the tension solve, the
  law), median over repeated calls along the default leg's task (the gait) [us]; target
  <= 25 (issue 11: estimation included). The controller is the ``nominal`` run's
  (:func:`~mbcdr_pin.sim.scenarios.make_controller` with the merged options: the model's
  default gains). ``smc_tick_us_median``: the paper's SMC, timed in the same run, and
  ``tick_ratio_to_smc``.
* ``closed_form_solve_us``: the closed-form tension solve alone, and
  ``smc_tick_ratio_to_solve`` (issue 14: the SMC's tick within 2x of it).
* ``supervisor_us_median_in_loop``: the safety supervisor's check per tick while running
  (issue 12: at most 5 us beyond the controller's tick), timed inside the nominal run.
* ``controller_tick_us_median_in_loop``: the same, timed inside the nominal run.
* ``plant_step_us`` (one velocity-Verlet step, one derivative, with the kernel that
  ``Plant`` picks: ``plant_kernel``), ``plant_step_us_reference_kernel`` (the same step
  with the reference kernel) and ``plant_derivative_us`` [us].
* ``loop_split_us_median``: the nominal run's in-loop split (median per tick of the
  controller, the supervisor, the plant, the sensors and the recorder, the summary's),
  ``loop_us_per_plant_step`` (the loop's wall time per plant step; ``_median``: the
  median tick's, without the ticks a shared machine preempted) and
  ``loop_ratio_to_plant_step`` (over ``plant_step_us``, timed in this run; MuJoCo's
  ``mj_step`` beside it: ``bench_plant_vs_mujoco.py``).
* ``realtime_factor_nominal``: simulated seconds per wall second of the ``nominal``
  scenario's loop (7.5 s of gait, controller at 1 kHz, plant at 0.5 ms, encoders and
  recording included); target >= 10. ``nominal_wall_s_total`` adds the set-up (the
  reference and the tension plan).

Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_us, pop_markdown, write_markdown  # noqa: E402

from mbcdr_pin import CableRobot  # noqa: E402
from mbcdr_pin.config.resources import default_cables  # noqa: E402
from mbcdr_pin.plan.reference import Reference, build_reference  # noqa: E402
from mbcdr_pin.plan.task import task_trajectory  # noqa: E402
from mbcdr_pin.report.metrics import summarize  # noqa: E402
from mbcdr_pin.sim.options import RunOptions, merge_options  # noqa: E402
from mbcdr_pin.sim.plant import Plant  # noqa: E402
from mbcdr_pin.sim.scenarios import make_controller, run_scenario  # noqa: E402


def _tick_us(robot: CableRobot, ref: Reference, options: RunOptions, kind: str, K: int,
             DT: float) -> float:
    """One controller's tick, median over repeated calls along the periodic task: the
    readings are the planned winch angles (1e-4 rad off), rates and tensions, so an
    estimating controller tracks them as it would a leg on its reference."""
    ctrl = make_controller(robot, ref, options, kind)
    ctrl.match_rate_filter(DT, options.encoder.cutoff_hz)
    ctrl.reset()
    plan = [ctrl.desired(k) for k in range(K)]
    q = np.ascontiguousarray([p[0] for p in plan]) + 1e-4
    dq = np.ascontiguousarray([p[1] for p in plan])
    T = np.ascontiguousarray([p[2] for p in plan])
    ctrl.start(q[0], dq[0], T[0])
    ctrl.tick(0, 0.0, q[0], dq[0], T[0])
    k_now = [0]

    def tick() -> None:
        k = k_now[0] = (k_now[0] + 1) % K
        ctrl.tick(k, k * DT, q[k], dq[k], T[k])

    return median_us(tick, number=2000)


def main(argv: list[str] | None = None) -> None:
    markdown, _ = pop_markdown(sys.argv[1:] if argv is None else list(argv))
    robot = CableRobot.from_files(None, default_cables())
    options = merge_options(robot, "nominal")  # the nominal run's controller and steps
    DT = options.dt_control
    task = task_trajectory(robot)  # the cable file's task: the gait
    K = int(round(task.span / DT))
    ref = build_reference(robot, task.trajectory, np.arange(K) * DT)
    tick_us = {kind: _tick_us(robot, ref, options, kind, K, DT)
               for kind in (options.controller, "smc")}
    # the one call a tick cannot avoid: the closed-form tension solve, same instances
    solver = make_controller(robot, ref, options, "smc").solver
    k_solve = [0]

    def solve() -> None:
        k = k_solve[0] = (k_solve[0] + 1) % K
        solver.solve(ref.W[k], ref.U[k])

    solve_us = median_us(solve, number=2000)

    plant = Plant(robot, dt=options.dt_plant, integrator=options.integrator)
    q0, dq0, T0 = make_controller(robot, ref, options, "smc").desired(0)  # the plan at t = 0
    plant.reset(plant.pack(ref.theta[0], ref.dtheta[0], q0, dq0), tau=-plant.r * T0)
    step_us = median_us(plant.step, number=200, repeat=5)
    # the same step with the reference kernel (mbcdr_pin.sim.plant, "Hot path"), timed
    # right after, for the ratio
    plant_ref = Plant(robot, dt=options.dt_plant, integrator=options.integrator,
                      kernel="reference")
    plant_ref.reset(plant.pack(ref.theta[0], ref.dtheta[0], q0, dq0), tau=-plant.r * T0)
    step_ref_us = median_us(plant_ref.step, number=200, repeat=5)
    P, V, A = plant.z[:plant._np], plant.z[plant._np:], plant._acc
    deriv_us = median_us(lambda: plant._accel(P, V, 0.0, A), number=1000)

    t0 = time.perf_counter()
    (run,) = run_scenario(robot, options)
    total = time.perf_counter() - t0
    summary = summarize(run.result)
    result = {
        "robot": f"default leg (3 DOF, 4 cables), task: {task.source}",
        "controller": options.controller,
        "controller_tick_us_median": tick_us[options.controller],
        "controller_tick_us_median_in_loop": summary["controller_tick_us_median"],
        "smc_tick_us_median": tick_us["smc"],
        "supervisor_us_median_in_loop": summary.get("supervisor_us_median"),
        "target_supervisor_us": 5.0,
        "tick_ratio_to_smc": tick_us[options.controller] / tick_us["smc"],
        "closed_form_solve_us": solve_us,
        "smc_tick_ratio_to_solve": tick_us["smc"] / solve_us,
        "target_smc_tick_ratio_to_solve": 2.0,
        "target_controller_tick_us": 25.0,
        "plant_kernel": plant.kernel,
        "plant_step_us": step_us,
        "plant_step_us_reference_kernel": step_ref_us,
        "plant_derivative_us": deriv_us,
        "plant": f"{run.result.meta['integrator']}, dt_plant {run.result.meta['dt_plant']} s, "
                 f"dt_control {run.result.meta['dt_control']} s",
        "loop_split_us_median": run.result.meta.loop_split_us_median,
        "loop_us_per_plant_step": summary.get("loop_us_per_plant_step"),
        "loop_us_per_plant_step_median": summary.get("loop_us_per_plant_step_median"),
        "loop_ratio_to_plant_step": (summary["loop_us_per_plant_step"] / step_us
                                     if summary.get("loop_us_per_plant_step") else None),
        "realtime_factor_nominal": summary["realtime_factor"],
        "target_realtime_factor": 25.0,
        "nominal_simulated_s": run.result.duration,
        "nominal_wall_s_loop": run.result.meta["wall_time_s"],
        "nominal_wall_s_total": total,
    }
    result = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in result.items()}
    if result["loop_split_us_median"] is not None:
        result["loop_split_us_median"] = {k: None if v is None else round(v, 3)
                                          for k, v in result["loop_split_us_median"].items()}
    print(json.dumps(result, indent=1))
    write_markdown(markdown, result, f"benchmarks/{Path(__file__).name}")


if __name__ == "__main__":
    main()
