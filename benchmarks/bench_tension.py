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

The instances are the default leg's along one default gait cycle at 1 kHz
(:func:`leg_instances`); ``--synthetic`` uses a smooth seeded random path instead
(:func:`instances`). Infeasible instances are made from them by pushing U out of reach.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from mbcdr_pin.tension import TensionSolver

N_JOINTS, N_CABLES = 3, 4
T_MIN, T_MAX = 5.0, 70.0     # [N]


def instances(n_samples: int = 1000, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, U) along one gait-like cycle sampled ``n_samples`` times (1 kHz for 1 s).

    W(t) (3 × 4) [m]: moment arms of a few centimetres that vary smoothly with the phase,
    projected so that a positive vector p(t) stays in the null space (force closure).
    U(t) = W(t) T*(t) [N·m] with smooth tensions T*(t) inside [T_MIN, T_MAX], so that
    every instance is feasible and consecutive instances are close (warm start matters).
    """
    rng = np.random.default_rng(seed)
    w_mean = rng.normal(0.0, 0.05, (N_JOINTS, N_CABLES))
    w_sin = rng.normal(0.0, 0.01, (N_JOINTS, N_CABLES))
    w_cos2 = rng.normal(0.0, 0.01, (N_JOINTS, N_CABLES))
    p_mean = rng.uniform(0.7, 1.3, N_CABLES)
    shift = rng.uniform(0.0, 2.0 * np.pi, N_CABLES)
    out = []
    for k in range(n_samples):
        phase = 2.0 * np.pi * k / n_samples
        p = p_mean * (1.0 + 0.2 * np.sin(phase + shift))
        w0 = w_mean + w_sin * np.sin(phase) + w_cos2 * np.cos(2.0 * phase)
        W = w0 - np.outer(w0 @ p, p) / (p @ p)
        t_star = 37.5 + 31.0 * np.sin(phase + shift) ** 3          # [N], touches ~6.5–68.5
        out.append((np.ascontiguousarray(W), W @ t_star))
    return out


def leg_instances(dt: float = 1e-3) -> tuple[list[tuple[np.ndarray, np.ndarray]], float, float]:
    """(W, U) of the default leg along one default gait cycle at 1 kHz, and its bounds.

    U is the inverse dynamics of the reference (eq. 12), W = J_c^T (eq. 16): the
    instances the controller's feedforward solves.
    """
    from mbcdr_pin import CableRobot
    from mbcdr_pin.resources import default_cables
    from mbcdr_pin.trajectory import build_reference, default_trajectory

    robot = CableRobot.from_files(None, default_cables())
    traj = default_trajectory(robot)
    ref = build_reference(robot, traj, np.arange(0.0, traj.period, dt))
    insts = [(np.ascontiguousarray(ref.W[k]), ref.U[k].copy()) for k in range(len(ref))]
    return insts, float(robot.t_min.min()), float(robot.t_max.max())


def infeasible_instances(feasible: list[tuple[np.ndarray, np.ndarray]]
                         ) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(k, W_k, U) with U pushed out of what the box can produce, from the path's W_k.

    A mix of mildly infeasible instances (U moved by 1.2 to 5 times its norm; on these
    ProxSuite often runs to its iteration cap instead of reporting infeasibility) and far
    ones (|U| = 200 N·m). Instances that happen to stay feasible are skipped.
    """
    rng = np.random.default_rng(1)
    check = TensionSolver(N_JOINTS, N_CABLES, T_MIN, T_MAX, method="closed_form")
    out = []
    for k, (W, U) in enumerate(feasible):
        d = rng.normal(size=N_JOINTS)
        d /= np.linalg.norm(d)
        scale = (1.2, 2.0, 5.0, None)[k % 4]
        U_bad = 200.0 * d if scale is None else U + scale * np.linalg.norm(U) * d
        if not check.solve(W, U_bad).feasible:
            out.append((k, W, U_bad))
    return out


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


def bench_proxsuite_only(insts, repeat: int) -> list[int]:
    """Only ``update`` + ``solve`` of the solver's ProxSuite workspace (no verification)."""
    solver = TensionSolver(N_JOINTS, N_CABLES, T_MIN, T_MAX, method="proxsuite")
    solver.solve(*insts[0])
    qp = solver._qp                     # the workspace, reached into for this split only
    times = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for W, U in insts:
            t0 = clock()
            qp.update(A=W, b=U, update_preconditioner=False)
            qp.solve()
            times.append(clock() - t0)
    return times


def bench_quadprog(insts, repeat: int) -> list[int] | None:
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
    b = np.concatenate([np.zeros(N_JOINTS), np.full(m, T_MIN), np.full(m, -T_MAX)])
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
    args = parser.parse_args(argv)

    global T_MIN, T_MAX
    if args.synthetic:
        insts = instances(args.n_samples)
        source = "synthetic path"
    else:
        insts, T_MIN, T_MAX = leg_instances()
        source = "default leg, default gait cycle at 1 kHz"
    bad = infeasible_instances(insts)

    prox = TensionSolver(N_JOINTS, N_CABLES, T_MIN, T_MAX, method="proxsuite")
    prox.solve(*insts[0])                                       # first init, untimed
    t_prox, src_prox, it_prox = bench_solver(prox, insts, args.repeat)

    # The same instance again and again: the ProxSuite lower bound (no change to track).
    same = [insts[len(insts) // 3]] * min(len(insts), 500)
    t_same, _, _ = bench_solver(prox, same, args.repeat)

    closed = TensionSolver(N_JOINTS, N_CABLES, T_MIN, T_MAX, method="closed_form")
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

    t_quadprog = bench_quadprog(insts, args.repeat)
    t_qp_only = bench_proxsuite_only(insts, args.repeat)

    prox_us = _median_us(t_prox)
    out = {
        "instances": source,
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
    return out


if __name__ == "__main__":
    main()
