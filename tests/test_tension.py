"""Tests of the tension distribution, eq. (20) corrected: W T = U with W = J_cᵀ.

The answers are checked against mathematics (KKT conditions, the null-space line) and
against an independent QP solver (quadprog), not only for their shapes.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import (
    N_CABLES,
    N_JOINTS,
    SYNTH_T_MAX,
    SYNTH_T_MIN,
    feasible_instance,
    infeasible_instances,
    leg_tension_instances,
    random_structure,
    synthetic_path,
)
from scipy.optimize import lsq_linear

from mbcdr_pin.exceptions import ConfigError, ModelError
from mbcdr_pin.tension import (
    TensionResult,
    TensionSolver,
    closest_admissible,
    force_closure,
    nullspace_interval,
)

N, M = N_JOINTS, N_CABLES
T_MIN, T_MAX = SYNTH_T_MIN, SYNTH_T_MAX       # [N], positive: cables only pull
#: W of a leg whose null vector is (1, 1, 1, 1): the fourth cable balances the others.
W_BALANCED = np.array([[1.0, 0.0, 0.0, -1.0],
                       [0.0, 1.0, 0.0, -1.0],
                       [0.0, 0.0, 1.0, -1.0]])
#: ProxSuite's iteration caps in the tests: outer iterations, and inner ones per outer one.
MAX_ITER, MAX_ITER_IN = 20, 10


def center(objective: str, t_min: np.ndarray, t_max: np.ndarray) -> np.ndarray:
    """The point c of the objective ½‖T − c‖² [N]."""
    return np.zeros_like(t_min) if objective == "min_norm" else 0.5 * (t_min + t_max)


def quadprog_tensions(W, U, c, t_min, t_max) -> np.ndarray:
    """min ½‖T − c‖² s.t. W T = U, t_min ≤ T ≤ t_max, with quadprog (independent solver)."""
    quadprog = pytest.importorskip("quadprog")
    n, m = W.shape
    C = np.hstack([W.T, np.eye(m), -np.eye(m)])          # quadprog: Cᵀ x ≥ b, meq first
    b = np.concatenate([U, t_min, -t_max])
    return quadprog.solve_qp(np.eye(m), np.asarray(c, dtype=float), C, b, meq=n)[0]


def kkt_multipliers(W, T, c, t_min, t_max, tol=1e-7):
    """Multipliers (y, z) of T − c + Wᵀ y + z = 0 with z = 0 on the free cables.

    Returns (y, z, at_lo, at_hi, stationarity residual).
    """
    at_lo = T <= t_min + tol
    at_hi = T >= t_max - tol
    free = ~(at_lo | at_hi)
    y = np.linalg.lstsq(W[:, free].T, (c - T)[free], rcond=None)[0]
    z = c - T - W.T @ y
    z[free] = 0.0
    stationarity = np.linalg.norm(T - c + W.T @ y + z)
    return y, z, at_lo, at_hi, stationarity


# --------------------------------------------------------------------- KKT conditions
@pytest.mark.parametrize("objective", ["min_norm", "mid_range"])
@pytest.mark.parametrize("method", ["proxsuite", "closed_form"])
def test_kkt_conditions_hold_at_solution(objective, method):
    rng = np.random.default_rng(11)
    solver = TensionSolver(N, M, T_MIN, T_MAX, objective=objective, method=method)
    c = center(objective, T_MIN, T_MAX)
    n_active = 0
    for _ in range(100):
        W, U = feasible_instance(rng)
        res = solver.solve(W, U)
        T = res.T
        assert res.status == "optimal" and res.feasible
        # Primal feasibility: W T = U and the box.
        assert np.linalg.norm(W @ T - U) < 1e-8
        assert np.all(T >= T_MIN) and np.all(T <= T_MAX)
        # Stationarity with the sign convention T − c + Wᵀy + z = 0, z ≤ 0 at t_min,
        # z ≥ 0 at t_max, z = 0 elsewhere (complementary slackness).
        _, z, at_lo, at_hi, stat = kkt_multipliers(W, T, c, T_MIN, T_MAX)
        assert stat < 1e-7
        assert np.all(z[at_lo] <= 1e-7)
        assert np.all(z[at_hi] >= -1e-7)
        assert np.all(z[~(at_lo | at_hi)] == 0.0)
        assert np.all(np.abs(z * np.minimum(T - T_MIN, T_MAX - T)) < 1e-6)
        n_active += int(np.count_nonzero(at_lo | at_hi))
    assert n_active > 20          # the instances do exercise active bounds


def test_proxsuite_multipliers_follow_the_documented_sign_convention():
    # ProxSuite's own (y, z): H T + g + Wᵀ y + z = 0, z < 0 at t_min, z > 0 at t_max.
    rng = np.random.default_rng(12)
    solver = TensionSolver(N, M, T_MIN, T_MAX, objective="mid_range")
    c = center("mid_range", T_MIN, T_MAX)
    seen_lo = seen_hi = False
    for _ in range(60):
        W, U = feasible_instance(rng)
        res = solver.solve(W, U)
        assert res.solver == "proxsuite"
        y = solver._qp.results.y                 # the QP workspace, read for this test only
        z = solver._qp.results.z
        assert np.linalg.norm(res.T - c + W.T @ y + z) < 1e-6
        inactive = np.minimum(res.T - T_MIN, T_MAX - res.T) > 1e-6
        assert np.all(np.abs(z[inactive]) < 1e-6)
        lo = (res.T - T_MIN < 1e-6) & (np.abs(z) > 1e-6)
        hi = (T_MAX - res.T < 1e-6) & (np.abs(z) > 1e-6)
        assert np.all(z[lo] < 0.0) and np.all(z[hi] > 0.0)
        seen_lo |= bool(lo.any())
        seen_hi |= bool(hi.any())
    assert seen_lo and seen_hi


# ------------------------------------------------ agreement of three independent solvers
@pytest.mark.parametrize("objective", ["min_norm", "mid_range"])
def test_proxsuite_closed_form_and_quadprog_agree(objective):
    pytest.importorskip("quadprog")
    rng = np.random.default_rng(2024)
    prox = TensionSolver(N, M, T_MIN, T_MAX, objective=objective, method="proxsuite")
    closed = TensionSolver(N, M, T_MIN, T_MAX, objective=objective, method="closed_form")
    c = center(objective, T_MIN, T_MAX)
    worst = 0.0
    for _ in range(200):
        W, U = feasible_instance(rng)
        ref = quadprog_tensions(W, U, c, T_MIN, T_MAX)
        a = prox.solve(W, U)
        b = closed.solve(W, U)
        assert a.solver == "proxsuite" and b.solver == "closed_form"
        assert a.iterations > 0 and b.iterations == 0
        worst = max(worst, np.abs(a.T - ref).max(), np.abs(b.T - ref).max())
        assert np.abs(a.T - ref).max() < 1e-6
        assert np.abs(b.T - ref).max() < 1e-6
        assert np.abs(a.T - b.T).max() < 1e-6
        assert a.residual == pytest.approx(np.linalg.norm(W @ a.T - U), abs=1e-12)
        assert a.margin == pytest.approx(np.min(np.minimum(a.T - T_MIN, T_MAX - a.T)))
        assert b.margin == pytest.approx(np.min(np.minimum(b.T - T_MIN, T_MAX - b.T)))
    assert worst < 1e-6


def test_closed_form_lies_on_the_nullspace_line():
    # The fast cofactor closed form against the SVD line of nullspace_interval.
    rng = np.random.default_rng(5)
    closed = TensionSolver(N, M, T_MIN, T_MAX, method="closed_form", objective="min_norm")
    for _ in range(50):
        W, U = feasible_instance(rng)
        T_p, nu, lam_lo, lam_hi = nullspace_interval(W, U, T_MIN, T_MAX)
        lam_star = float(np.clip(-(nu @ T_p), lam_lo, lam_hi))     # min_norm: T_p ⊥ nu
        np.testing.assert_allclose(closed.solve(W, U).T, T_p + lam_star * nu, atol=1e-9)


@pytest.fixture(scope="module")
def leg_instances():
    """The leg's tension problems along its default gait at 1 kHz (2500 instances)."""
    return leg_tension_instances()


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["min_norm", "mid_range"])
def test_leg_gait_instances_agree_with_quadprog(leg_instances, objective):
    # The problems the controller's feedforward solves (and benchmarks/bench_tension.py
    # times): warm started along the gait, every instance is feasible and optimal.
    pytest.importorskip("quadprog")
    inst = leg_instances
    assert len(inst) == 2500 and inst.W.shape[1:] == (N, M)
    c = center(objective, inst.t_min, inst.t_max)
    solver = TensionSolver(N, M, inst.t_min, inst.t_max, objective=objective,
                           method="proxsuite")
    for k, (W, U) in enumerate(inst.pairs()):
        res = solver.solve(W, U)
        assert res.feasible, k
        if k % 10 == 0:
            ref = quadprog_tensions(W, U, c, inst.t_min, inst.t_max)
            np.testing.assert_allclose(res.T, ref, atol=1e-6)
    assert np.abs(inst.U).max() > 1.0                   # gravity alone needs N m


@pytest.mark.parametrize(("n", "m"), [(3, 6), (2, 3), (6, 7)])
def test_other_sizes_agree_with_quadprog(n, m):
    pytest.importorskip("quadprog")
    rng = np.random.default_rng(100 + 10 * n + m)
    t_min = rng.uniform(2.0, 8.0, m)
    t_max = t_min + rng.uniform(40.0, 80.0, m)
    for objective in ("min_norm", "mid_range"):
        c = center(objective, t_min, t_max)
        solver = TensionSolver(n, m, t_min, t_max, objective=objective, method="auto")
        for _ in range(30):
            W, U = feasible_instance(rng, t_min, t_max, n, m)
            res = solver.solve(W, U)
            assert res.feasible
            ref = quadprog_tensions(W, U, c, t_min, t_max)
            np.testing.assert_allclose(res.T, ref, atol=1e-6)
        assert solver.solve(W, U).solver == ("closed_form" if m == n + 1 else "proxsuite")


def test_exact_fallback_when_the_qp_cannot_converge():
    # max_iter = 1 leaves ProxSuite unconverged: the exact fallback must still be optimal,
    # for m − n = 1 (closed form) and m − n > 1 (bounded least squares + active set).
    pytest.importorskip("quadprog")
    rng = np.random.default_rng(8)
    for n, m in ((3, 4), (3, 6)):
        t_min = np.full(m, 5.0)
        t_max = np.full(m, 70.0)
        solver = TensionSolver(n, m, t_min, t_max, max_iter=1, max_iter_in=1, objective="min_norm")
        n_fallback = 0
        for _ in range(30):
            W, U = feasible_instance(rng, t_min, t_max, n, m)
            res = solver.solve(W, U)
            assert res.feasible
            n_fallback += res.solver == "fallback"
            np.testing.assert_allclose(res.T, quadprog_tensions(W, U, np.zeros(m), t_min,
                                                                t_max), atol=1e-6)
        assert n_fallback > 15


def test_false_infeasibility_of_proxsuite_is_overruled():
    # Nearly singular W (smallest singular value ~1e-3 of the largest): ProxSuite 0.8.0
    # reports PROXQP_PRIMAL_INFEASIBLE on some of these feasible instances. The
    # verification must overrule it and give the exact optimum.
    pytest.importorskip("quadprog")
    rng = np.random.default_rng(5)
    solver = TensionSolver(N, M, 5.0, 70.0, objective="min_norm")
    lo, hi = np.full(M, 5.0), np.full(M, 70.0)
    n_fallback = 0
    for _ in range(400):
        p = rng.uniform(0.05, 1.5, M)
        w0 = rng.normal(0.0, 0.05, (N, M))
        W = w0 - np.outer(w0 @ p, p) / (p @ p)
        U = W @ rng.uniform(5.0, 70.0, M)
        res = solver.solve(W, U)
        assert res.feasible
        n_fallback += res.solver == "fallback"
        np.testing.assert_allclose(res.T, quadprog_tensions(W, U, np.zeros(M), lo, hi),
                                   atol=1e-6)
    assert n_fallback >= 1


# ------------------------------------------------------------------- infeasible cases
@pytest.mark.parametrize("method", ["proxsuite", "closed_form"])
def test_infeasible_instances_return_least_violation(method):
    # The solve ends with a decision: ProxSuite's work is capped (res.iterations counts
    # its inner iterations) and an exact method returns the status. How long that takes
    # is measured by benchmarks/bench_tension.py (infeasible_detection_us).
    solver = TensionSolver(N, M, T_MIN, T_MAX, method=method, max_iter=MAX_ITER,
                           max_iter_in=MAX_ITER_IN, objective="min_norm")
    rng = np.random.default_rng(3)
    for W, U in infeasible_instances():
        solver.solve(*feasible_instance(rng))           # a warm start to break, each time
        res = solver.solve(W, U)
        assert res.iterations <= MAX_ITER * MAX_ITER_IN
        assert res.solver == ("fallback" if method == "proxsuite" else "closed_form")
        assert res.status == "infeasible" and not res.feasible
        assert np.all(res.T >= T_MIN - 1e-9) and np.all(res.T <= T_MAX + 1e-9)
        assert res.margin >= 0.0
        assert res.residual == pytest.approx(np.linalg.norm(W @ res.T - U), abs=1e-12)
        # The true least violation, by another algorithm (trust region reflective).
        ref = lsq_linear(W, U, bounds=(T_MIN, T_MAX), method="trf", tol=1e-12)
        least = np.linalg.norm(W @ ref.x - U)
        assert res.residual > 1e-3
        assert res.residual == pytest.approx(least, rel=1e-6, abs=1e-9)


def test_least_violation_against_quadprog():
    # min ‖W T − U‖² over the box as a QP (a tiny ridge makes quadprog's H definite).
    quadprog = pytest.importorskip("quadprog")
    for W, U in infeasible_instances():
        T = closest_admissible(W, U, T_MIN, T_MAX)
        H = W.T @ W + 1e-10 * np.eye(M)
        C = np.hstack([np.eye(M), -np.eye(M)])
        x = quadprog.solve_qp(H, W.T @ U, C, np.concatenate([T_MIN, -T_MAX]))[0]
        assert np.linalg.norm(W @ T - U) == pytest.approx(np.linalg.norm(W @ x - U),
                                                          rel=1e-6)


def test_solver_recovers_after_infeasible_instance():
    rng = np.random.default_rng(4)
    solver = TensionSolver(N, M, T_MIN, T_MAX, objective="min_norm")
    closed = TensionSolver(N, M, T_MIN, T_MAX, method="closed_form", objective="min_norm")
    for W_bad, U_bad in infeasible_instances()[:5]:
        assert solver.solve(W_bad, U_bad).status == "infeasible"
        W, U = feasible_instance(rng)
        res = solver.solve(W, U)
        assert res.feasible
        np.testing.assert_allclose(res.T, closed.solve(W, U).T, atol=1e-6)


@pytest.mark.parametrize("method", ["proxsuite", "closed_form"])
def test_rank_deficient_structure_matrix(method):
    # Rows 0 and 1 are parallel (a singular posture): the null space is a plane, not a
    # line, and the closed form hands over to the exact bounded-least-squares path.
    W = np.array([[1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0], [0.0, 1.0, 0.0, -1.0]])
    U = W @ np.array([10.0, 30.0, 20.0, 12.0])
    res = TensionSolver(N, M, T_MIN, T_MAX, method=method, objective="min_norm").solve(W, U)
    assert res.feasible and res.residual < 1e-9
    _, z, at_lo, at_hi, stat = kkt_multipliers(W, res.T, np.zeros(M), T_MIN, T_MAX)
    assert stat < 1e-7 and np.all(z[at_lo] <= 1e-7) and np.all(z[at_hi] >= -1e-7)
    # The same problem without the redundant row, by quadprog.
    ref = quadprog_tensions(W[[0, 2]], U[[0, 2]], np.zeros(M), T_MIN, T_MAX)
    np.testing.assert_allclose(res.T, ref, atol=1e-6)
    # Infeasible along the redundant rows: U_1 != 2 U_0.
    bad = TensionSolver(N, M, T_MIN, T_MAX, method=method,
                        objective="min_norm").solve(W, U + [0.0, 5.0, 0.0])
    assert bad.status == "infeasible" and bad.residual == pytest.approx(np.sqrt(5.0), rel=1e-6)


def test_closest_admissible_of_feasible_instance_solves_w_t_eq_u():
    rng = np.random.default_rng(9)
    for _ in range(20):
        W, U = feasible_instance(rng)
        T = closest_admissible(W, U, T_MIN, T_MAX)
        assert np.linalg.norm(W @ T - U) < 1e-9
        assert np.all(T >= T_MIN) and np.all(T <= T_MAX)


# ----------------------------------------------------------------------- warm start
def test_same_instance_twice_gives_same_answer():
    rng = np.random.default_rng(13)
    solver = TensionSolver(N, M, T_MIN, T_MAX, objective="min_norm")
    for _ in range(20):
        W, U = feasible_instance(rng)
        first = solver.solve(W, U)
        second = solver.solve(W, U)
        np.testing.assert_allclose(second.T, first.T, atol=1e-8)
        assert second.iterations <= first.iterations


def test_warm_start_along_a_path_is_continuous_and_matches_cold_solves():
    path = synthetic_path(1000, seed=0, t_min=T_MIN, t_max=T_MAX).pairs()
    warm = TensionSolver(N, M, T_MIN, T_MAX, objective="mid_range")
    closed = TensionSolver(N, M, T_MIN, T_MAX, objective="mid_range", method="closed_form")
    previous = None
    iterations = []
    for W, U in path:
        res = warm.solve(W, U)
        assert res.feasible and res.solver == "proxsuite"
        np.testing.assert_allclose(res.T, closed.solve(W, U).T, atol=1e-6)
        if previous is not None:
            assert np.abs(res.T - previous).max() < 2.0          # [N] per small step
        previous = res.T
        iterations.append(res.iterations)
    cold = TensionSolver(N, M, T_MIN, T_MAX, objective="mid_range")
    cold_iterations = []
    for W, U in path[::10]:
        cold.reset()
        cold_iterations.append(cold.solve(W, U).iterations)
    assert np.median(iterations) < np.median(cold_iterations)   # warm start does help


def test_reset_drops_the_warm_start():
    rng = np.random.default_rng(14)
    solver = TensionSolver(N, M, T_MIN, T_MAX, objective="min_norm")
    W, U = feasible_instance(rng)
    a = solver.solve(W, U)
    solver.reset()
    b = solver.solve(W, U)
    np.testing.assert_allclose(a.T, b.T, atol=1e-8)
    assert b.iterations == a.iterations       # the same cold solve, from scratch


# ----------------------------------------------- null-space interval and force closure
def test_nullspace_interval_on_hand_built_case():
    # W T = U: T_j − T_3 = U_j, so T = (U_0, U_1, U_2, 0) + μ (1, 1, 1, 1).
    U = np.array([1.0, 2.0, 3.0])
    T_p, nu, lam_lo, lam_hi = nullspace_interval(W_BALANCED, U, 5.0, 70.0)
    np.testing.assert_allclose(nu, [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(T_p, [-0.5, 0.5, 1.5, -1.5], atol=1e-12)   # Σ T_p = 0
    # 5 ≤ T_p + λ/2 ≤ 70: λ ≥ 2 (5 + 1.5) = 13 and λ ≤ 2 (70 − 1.5) = 137.
    assert lam_lo == pytest.approx(13.0)
    assert lam_hi == pytest.approx(137.0)
    # U_2 − U_0 = 70 would need the spread T_2 − T_0 = 70 > 70 − 5: infeasible.
    _, _, lam_lo, lam_hi = nullspace_interval(W_BALANCED, np.array([0.0, 0.0, 70.0]),
                                              5.0, 70.0)
    assert lam_lo > lam_hi
    assert lam_lo - lam_hi == pytest.approx(2.0 * 5.0)      # short by 5 N on 1/2-vector


def test_nullspace_interval_rejects_bad_shapes_and_rank():
    with pytest.raises(ModelError):
        nullspace_interval(np.zeros((3, 5)), np.zeros(3), 1.0, 2.0)
    rank2 = np.array([[1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0], [0.0, 1.0, 0.0, -1.0]])
    with pytest.raises(ModelError):
        nullspace_interval(rank2, np.zeros(3), 1.0, 2.0)


def test_force_closure_hand_built():
    ok, nu = force_closure(W_BALANCED)
    assert ok
    np.testing.assert_allclose(nu, [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    flipped = W_BALANCED.copy()
    flipped[0, 3] = 1.0                          # null vector (−1, 1, 1, 1)/2
    ok, nu = force_closure(flipped)
    assert not ok
    np.testing.assert_allclose(np.abs(nu), [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    assert np.linalg.norm(flipped @ nu) < 1e-12
    # A zero entry is not strictly positive: cable 3 carries no internal tension.
    ok, _ = force_closure(np.array([[1.0, -1.0, 0.0, 0.0],
                                    [0.0, 1.0, -1.0, 0.0],
                                    [0.0, 0.0, 0.0, 1.0]]))
    assert not ok


def test_force_closure_with_more_redundancy():
    # m − n = 2: null space {(a, a, b, b)}: contains (1, 1, 1, 1).
    ok, nu = force_closure(np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]]))
    assert ok and np.all(nu > 0.0)
    np.testing.assert_allclose(nu, [0.5, 0.5, 0.5, 0.5], atol=1e-9)
    # Null space {(a, a, b, −b)}: never strictly positive.
    ok, nu = force_closure(np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]]))
    assert not ok
    # Duplicated cables of a force-closed leg stay force-closed.
    ok, nu = force_closure(np.hstack([W_BALANCED, 2.0 * W_BALANCED]))
    assert ok and np.linalg.norm(np.hstack([W_BALANCED, 2.0 * W_BALANCED]) @ nu) < 1e-9
    # Random W built with a positive null vector.
    W = random_structure(np.random.default_rng(1), 3, 6)
    ok, nu = force_closure(W)
    assert ok and np.all(nu > 0.0) and np.linalg.norm(W @ nu) < 1e-9


# ------------------------------------------------------------------- configuration
@pytest.mark.parametrize(("kwargs", "key"), [
    ({"t_min": [5.0, 5.0, 5.0]}, "t_min"),                      # wrong size
    ({"t_max": np.full((2, 2), 70.0)}, "t_max"),
    ({"t_min": [5.0, 0.0, 5.0, 5.0]}, "t_min[1]"),              # not taut
    ({"t_min": [5.0, 5.0, 5.0, 80.0]}, "t_max[3]"),             # t_min >= t_max
    ({"t_min": 70.0}, "t_max[0]"),
    ({"t_max": [70.0, np.inf, 70.0, 70.0]}, "t_max[1]"),
    ({"objective": "max_norm"}, "objective"),
    ({"method": "cvxpy"}, "method"),
    ({"m": 2}, "m"),
    ({"n": 0}, "n"),
    ({"n": 2, "method": "closed_form"}, "method"),             # m − n = 2
    ({"eps_abs": 0.0}, "eps_abs"),
    ({"max_iter": 0}, "max_iter"),
    ({"feasibility_tol": -1.0}, "feasibility_tol"),
])
def test_constructor_validation(kwargs, key):
    args = {"n": N, "m": M, "t_min": 5.0, "t_max": 70.0, **kwargs}
    with pytest.raises(ConfigError) as info:
        TensionSolver(args.pop("n"), args.pop("m"), args.pop("t_min"), args.pop("t_max"),
                      **args)
    assert info.value.key == key
    assert key.split("[")[0] in str(info.value)


def test_scalar_bounds_broadcast():
    solver = TensionSolver(N, M, 5.0, 70.0, objective="min_norm")
    np.testing.assert_array_equal(solver.t_min, np.full(M, 5.0))
    np.testing.assert_array_equal(solver.t_ref, np.full(M, 37.5))


# ------------------------------------------------------- paper correction (item 7)
def test_paper_bounds_are_refused_and_would_let_a_cable_push():
    # Section 4 of the paper: T_min = −70 N, T_max = 70 N. Refused, naming t_min.
    with pytest.raises(ConfigError, match="t_min"):
        TensionSolver(N, M, -70.0, 70.0, objective="min_norm")
    # What the negative bound would allow: for W_BALANCED and U = (1, 2, 3) N·m, the
    # min-norm solution (1 − 1.5, 2 − 1.5, 3 − 1.5, −1.5) N lies inside [−70, 70]:
    # cables 0 and 3 would push.
    U = np.array([1.0, 2.0, 3.0])
    pushing = quadprog_tensions(W_BALANCED, U, np.zeros(M), np.full(M, -70.0),
                                np.full(M, 70.0))
    np.testing.assert_allclose(pushing, [-0.5, 0.5, 1.5, -1.5], atol=1e-9)
    assert pushing.min() < 0.0
    # With a positive lower bound every cable pulls, at least t_min.
    for method in ("proxsuite", "closed_form"):
        res = TensionSolver(N, M, 5.0, 70.0, method=method,
                            objective="min_norm").solve(W_BALANCED, U)
        assert res.feasible
        np.testing.assert_allclose(res.T, [6.0, 7.0, 8.0, 5.0], atol=1e-6)   # λ = 13
        assert np.all(res.T >= 5.0)
        np.testing.assert_allclose(W_BALANCED @ res.T, U, atol=1e-8)


def test_result_is_a_plain_dataclass():
    res = TensionResult(np.array([1.0, 2.0]), "infeasible", 0.5, 0.0, 1e-6, 0)
    assert not res.feasible
    assert TensionResult(np.array([1.0]), "optimal", 0.0, 0.0, 0.0, 0).feasible
