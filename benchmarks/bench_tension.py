"""Benchmark of the tension distribution (eq. (20), corrected: W T = U).

Prints one JSON object: median microseconds per call of

- ``proxsuite_warm_us``: :meth:`TensionSolver.solve` (ProxSuite, warm started from the
  previous instance of the path, verification included);
- ``closed_form_us``: the closed form for m − n = 1;
- ``infeasible_detection_us``: a ProxSuite solve of an infeasible instance, right after
  a feasible one (the warm start that misleads the QP), fallback included;
- ``quadprog_us``: quadprog on the same feasible instances;
- ``ratio_quadprog_over_proxsuite``.

Usage::

    python benchmarks/bench_tension.py [--n-samples 1000] [--repeat 5]

The instances are the shared test problems of ``tests/problems.py``: the default leg's
along one default gait cycle at 1 kHz, with the leg's bounds
(:func:`problems.leg_tension_instances`); ``--synthetic`` uses a smooth seeded random
path instead (:func:`problems.synthetic_path`, box 5-70 N). Infeasible instances are
made from them by pushing U out of reach (:func:`problems.unreachable_instances`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import problems  # noqa: E402

from mbcdr_pin.tension import TensionSolver  # noqa: E402

N_JOINTS, N_CABLES = problems.N_JOINTS, problems.N_CABLES


def _median_us(samples_ns: list[int]) -> float:
    return float(np.median(samples_ns)) / 1e3


def bench_solver(solver: TensionSolver, insts,
                 repeat: int) -> tuple[list[int], list[str], list[int]]:
    """Time ``solver.solve`` along the path, ``repeat`` times."""
    times, sources, iterations = [], [], []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for W, U in insts:
            t0 = clock()
            res = solver.solve(W, U)
            times.append(clock() - t0)
            sources.append(res.solver)
            iterations.append(res.iterations)
    return times, sources, iterations


def bench_proxsuite_only(insts, t_min: np.ndarray, t_max: np.ndarray,
                         repeat: int) -> list[int]:
    """Only ``update`` + ``solve`` of the ProxSuite QP inside the solver's workspace
    (:class:`~mbcdr_pin.tension.workspace.ProxQPWorkspace`; no verification)."""
    solver = TensionSolver(N_JOINTS, N_CABLES, t_min, t_max, method="proxsuite")
    solver.solve(*insts[0])
    qp = solver._qp._qp                 # the workspace's QP, reached into for this split only
    times = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for W, U in insts:
            t0 = clock()
            qp.update(A=W, b=U, update_preconditioner=False)
            qp.solve()
            times.append(clock() - t0)
    return times


def bench_quadprog(insts, t_min: np.ndarray, t_max: np.ndarray,
                   repeat: int) -> list[int] | None:
    """quadprog on the same instances (min ½ TᵀT, W T = U, box), or None if missing."""
    try:
        import quadprog
    except ImportError:
        return None
    m = N_CABLES
    H = np.eye(m)
    a = np.zeros(m)
    C = np.zeros((m, N_JOINTS + 2 * m))
    C[:, N_JOINTS:N_JOINTS + m] = np.eye(m)
    C[:, N_JOINTS + m:] = -np.eye(m)
    b = np.concatenate([np.zeros(N_JOINTS), t_min, -t_max])
    times = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for W, U in insts:
            t0 = clock()
            C[:, :N_JOINTS] = W.T
            b[:N_JOINTS] = U
            quadprog.solve_qp(H, a, C, b, N_JOINTS)
            times.append(clock() - t0)
    return times


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-samples", type=int, default=1000,
                        help="instances along the synthetic path (default 1000)")
    parser.add_argument("--repeat", type=int, default=5, help="passes over the path")
    parser.add_argument("--synthetic", action="store_true",
                        help="a synthetic random path instead of the default leg's gait")
    parser.add_argument("--markdown", metavar="PATH", help="also write a Markdown table")
    args = parser.parse_args(argv)

    if args.synthetic:
        inst = problems.synthetic_path(args.n_samples)
    else:
        inst = problems.leg_tension_instances()
    insts = inst.pairs()
    t_min, t_max = inst.t_min, inst.t_max
    bad = problems.unreachable_instances(inst)

    prox = TensionSolver(N_JOINTS, N_CABLES, t_min, t_max, method="proxsuite")
    prox.solve(*insts[0])                                       # first init, untimed
    t_prox, src_prox, it_prox = bench_solver(prox, insts, args.repeat)

    # The same instance again and again: the ProxSuite lower bound (no change to track).
    same = [insts[len(insts) // 3]] * min(len(insts), 500)
    t_same, _, _ = bench_solver(prox, same, args.repeat)

    closed = TensionSolver(N_JOINTS, N_CABLES, t_min, t_max, method="closed_form")
    t_closed, _, _ = bench_solver(closed, insts, args.repeat)

    # Infeasible instances, each right after a feasible solve (a good warm start that
    # misleads the QP); only the infeasible call is timed.
    t_inf, t_inf_cf, statuses = [], [], []
    clock = time.perf_counter_ns
    for _ in range(args.repeat):
        for k, Wb, Ub in bad[:300]:
            prox.solve(*insts[k])
            t0 = clock()
            res = prox.solve(Wb, Ub)
            t_inf.append(clock() - t0)
            statuses.append(res.status)
            t0 = clock()
            closed.solve(Wb, Ub)
            t_inf_cf.append(clock() - t0)

    t_quadprog = bench_quadprog(insts, t_min, t_max, args.repeat)
    t_qp_only = bench_proxsuite_only(insts, t_min, t_max, args.repeat)

    prox_us = _median_us(t_prox)
    out = {
        "instances": inst.source,
        "n_samples": len(insts),
        "repeat": args.repeat,
        "proxsuite_warm_us": round(prox_us, 2),
        "proxsuite_warm_p99_us": round(float(np.percentile(t_prox, 99)) / 1e3, 2),
        "proxsuite_iterations_median": float(np.median(it_prox)),
        "proxsuite_fallbacks": int(sum(s != "proxsuite" for s in src_prox)),
        "proxsuite_update_solve_only_us": round(_median_us(t_qp_only), 2),
        "proxsuite_same_instance_us": round(_median_us(t_same), 2),
        "closed_form_us": round(_median_us(t_closed), 2),
        "infeasible_detection_us": round(_median_us(t_inf), 2),
        "infeasible_detection_p99_us": round(float(np.percentile(t_inf, 99)) / 1e3, 2),
        "infeasible_detection_max_us": round(max(t_inf) / 1e3, 2),
        "infeasible_detection_closed_form_us": round(_median_us(t_inf_cf), 2),
        "infeasible_detected": int(sum(s == "infeasible" for s in statuses)),
        "infeasible_instances": len(statuses),
        "quadprog_us": None,
        "ratio_quadprog_over_proxsuite": None,
    }
    if t_quadprog is not None:
        q_us = _median_us(t_quadprog)
        out["quadprog_us"] = round(q_us, 2)
        out["ratio_quadprog_over_proxsuite"] = round(q_us / prox_us, 3)
    print(json.dumps(out))
    from _timing import write_markdown

    write_markdown(args.markdown, out, "benchmarks/bench_tension.py")
    return out


if __name__ == "__main__":
    main()
