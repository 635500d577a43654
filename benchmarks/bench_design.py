"""Benchmark of ``mbcdr design`` on the shipped leg and its gait (the issue's target: a
layout with a worst-case tension margin of at least 45 N within 60 s).

The search starts from scratch (the shipped layout is *not* put into the population,
unlike ``mbcdr design``'s default), seed 0, in the leg's default frame, and the layout it
writes is checked as ``mbcdr check`` does (250 samples, coal's distances). Prints one
JSON object:

- ``margin_n``: the written layout's worst-case margin over the check's samples [N];
- ``seconds``: wall time of the whole design (set-up, search, verification, writing) [s];
- ``seconds_to_45n``: when the search's best feasible candidate first reached 45 N on
  its own samples [s] (``null`` if never);
- ``evaluations``, ``generations``, ``feasible``, ``target_met`` (margin >= 45 N and
  seconds <= 60);
- ``evaluation_us_per_candidate``: one batched evaluation of 100 candidates over the
  design's samples (``DESIGN_SAMPLES``), per candidate [us] (median of 7).

Usage::

    python benchmarks/bench_design.py [--time-limit 60] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import problems  # noqa: E402
from _timing import median_us  # noqa: E402

from mbcdr_pin.analysis.design import DesignProblem, SearchSettings, default_frame  # noqa: E402
from mbcdr_pin.plan.reference import build_reference  # noqa: E402
from mbcdr_pin.plan.task import task_trajectory  # noqa: E402
from mbcdr_pin.studies.layout_design import DESIGN_SAMPLES, design_file  # noqa: E402

TARGET_N, TARGET_S = 45.0, 60.0


from _timing import dumps, take_markdown_option  # noqa: E402  (benchmarks/ is on sys.path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=TARGET_S)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    robot = problems.leg_robot()
    task = task_trajectory(robot)
    ref = build_reference(robot, task.trajectory,
                          np.linspace(0.0, task.span, DESIGN_SAMPLES, endpoint=False))
    problem = DesignProblem([(robot, ref)], default_frame(robot, ref))
    X = np.random.default_rng(0).random((100, problem.dim))
    per_candidate = median_us(lambda: problem.evaluate(X), number=1, repeat=7) / 100

    t0 = time.perf_counter()
    reached: list[float] = []

    def progress(gen: int, margin: float, feasible: bool) -> None:
        if feasible and margin >= TARGET_N and not reached:
            reached.append(time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as tmp:
        outcome = design_file(robot, task, Path(tmp) / "designed.yaml",
                              search=SearchSettings(seed=args.seed,
                                                    time_limit=args.time_limit - 2.0,
                                                    start=False, progress=progress))
    seconds = time.perf_counter() - t0
    res = outcome.result
    print(dumps({
        "margin_n": round(outcome.margin, 3),
        "seconds": round(seconds, 2),
        "seconds_to_45n": round(reached[0], 2) if reached else None,
        "evaluations": res.evaluations,
        "generations": res.generations,
        "stopped": res.stopped,
        "feasible": outcome.feasible,
        "target_met": bool(outcome.feasible and outcome.margin >= TARGET_N
                           and seconds <= TARGET_S),
        "evaluation_us_per_candidate": round(per_candidate, 1),
        "design_samples": DESIGN_SAMPLES,
        "check_samples": int(outcome.report.t.size),
    }))


if __name__ == "__main__":
    take_markdown_option()
    main()
