"""Shared test problems: the robots, references and tension instances that the tests and
the benchmarks both build (in the manner of qpsolvers' ``tests/problems.py``).

Every function builds its problem afresh, so no caller can change another's: a
:class:`~mbcdr_pin.model.robot.CableRobot` owns its Pinocchio Data, and the arrays are new.

Robots and references
    :func:`leg_robot`, :func:`leg_gait`, :func:`leg_reference`: the shipped leg
    (``cables.yaml``) and its default gait reference at given times.
    :data:`MODEL_NAMES`, :func:`generic_robot`: the generic models of ``tests/models``.

Tension instances of eq. (20), corrected (W T = U, W = J_cᵀ, n = 3, m = 4)
    :func:`leg_tension_instances`: W and U along the leg's gait (the controller's
    feedforward problems). :func:`synthetic_path`: a smooth seeded path of
    force-closed W. :func:`random_structure`, :func:`feasible_instance`: single random
    feasible instances. :func:`infeasible_instances`: seeded infeasible ones (U out of
    reach, no force closure), :func:`unreachable_instances`: the instances of a path with
    U pushed out of reach.

The module imports from ``tests/`` (``sys.path`` holds it under pytest; a benchmark adds
it, as ``benchmarks/bench_playback.py`` does).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.plan.gait import GaitSpec, gait_trajectory
from mbcdr_pin.plan.joint_trajectory import JointTrajectory
from mbcdr_pin.plan.reference import Reference, build_reference
from mbcdr_pin.tension import TensionSolver

__all__ = [
    "LEG_DT",
    "MODEL_NAMES",
    "MODELS",
    "N_CABLES",
    "N_JOINTS",
    "SYNTH_T_MAX",
    "SYNTH_T_MIN",
    "TensionInstances",
    "feasible_instance",
    "generic_robot",
    "infeasible_instances",
    "leg_gait",
    "leg_reference",
    "leg_robot",
    "leg_tension_instances",
    "random_structure",
    "synthetic_path",
    "unreachable_instances",
]

#: The directory of the generic models (``<name>.yaml`` + ``<name>.urdf``).
MODELS = Path(__file__).resolve().parent / "models"
#: The generic models by name (the stems of ``tests/models/*.yaml``), sorted.
MODEL_NAMES: tuple[str, ...] = tuple(sorted(p.stem for p in MODELS.glob("*.yaml")))

#: The controller period the leg's instances are sampled at by default [s].
LEG_DT = 1e-3
#: The size of the tension problems: n joints, m cables.
N_JOINTS, N_CABLES = 3, 4
#: The box of the synthetic instances [N]: positive (cables only pull), and different per
#: cable so that per-cable bounds are exercised.
SYNTH_T_MIN = np.array([5.0, 4.0, 6.0, 5.0])
SYNTH_T_MAX = np.array([70.0, 65.0, 80.0, 70.0])


# --------------------------------------------------------------------------------------
# Robots and references
# --------------------------------------------------------------------------------------
def leg_robot() -> CableRobot:
    """The shipped leg: ``cables.yaml`` with its URDF (n = 3 joints, m = 4 cables)."""
    return CableRobot.from_files(None, default_cables())


def leg_gait(robot: CableRobot | None = None, spec: GaitSpec | None = None) -> JointTrajectory:
    """The leg's default gait (periodic, 2.5 s), or the gait of ``spec``."""
    robot = robot if robot is not None else leg_robot()
    return gait_trajectory(robot) if spec is None else gait_trajectory(robot, spec)


def leg_reference(t: np.ndarray | None = None, robot: CableRobot | None = None,
                  traj: JointTrajectory | None = None) -> Reference:
    """The leg's gait reference at times ``t`` [s] (default: one period every LEG_DT).

    Args:
        t: sample times [s].
        robot: the leg (default :func:`leg_robot`).
        traj: the joint trajectory (default :func:`leg_gait` of ``robot``).
    """
    robot = robot if robot is not None else leg_robot()
    traj = traj if traj is not None else leg_gait(robot)
    if t is None:
        t = traj.t0 + np.arange(int(round(traj.period / LEG_DT))) * LEG_DT
    return build_reference(robot, traj, np.asarray(t, dtype=float))


def generic_robot(name: str) -> CableRobot:
    """The generic model ``tests/models/<name>.yaml`` (one of :data:`MODEL_NAMES`)."""
    if name not in MODEL_NAMES:
        raise KeyError(f"unknown model {name!r}: one of {', '.join(MODEL_NAMES)}")
    return CableRobot.from_files(None, MODELS / f"{name}.yaml")


# --------------------------------------------------------------------------------------
# Tension instances
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TensionInstances:
    """K instances of W T = U with t_min <= T <= t_max.

    Attributes:
        W: structure matrices (K, n, m) [m], each C-contiguous.
        U: generalized forces (K, n) [N m].
        t_min, t_max: the box (m,) [N].
        t: the sample times (K,) [s] (the index for a synthetic path).
        source: what the instances are, in words.
    """

    W: np.ndarray
    U: np.ndarray
    t_min: np.ndarray
    t_max: np.ndarray
    t: np.ndarray
    source: str

    def __len__(self) -> int:
        return int(self.U.shape[0])

    def pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The instances as (W_k, U_k) pairs (views), in order."""
        return list(zip(self.W, self.U, strict=True))


def leg_tension_instances(dt: float = LEG_DT, periods: int = 1) -> TensionInstances:
    """W = J_cᵀ (eq. 16) and U = M θ̈ + N (eq. 12) of the leg along its default gait,
    every ``dt`` for ``periods`` periods, with the leg's own bounds: the instances the
    controller's feedforward solves."""
    robot = leg_robot()
    traj = leg_gait(robot)
    t = traj.t0 + np.arange(int(round(periods * traj.period / dt))) * dt
    ref = leg_reference(t, robot, traj)
    return TensionInstances(W=np.ascontiguousarray(ref.W), U=np.ascontiguousarray(ref.U),
                            t_min=np.array(robot.t_min, float),
                            t_max=np.array(robot.t_max, float), t=ref.t,
                            source=f"default leg, default gait at {1.0 / dt:g} Hz")


def random_structure(rng: np.random.Generator, n: int = N_JOINTS, m: int = N_CABLES,
                     cond_max: float = 10.0) -> np.ndarray:
    """A random n × m structure matrix [m] with a strictly positive null vector.

    Rows are moment arms of a few centimetres, projected orthogonally to a random
    positive vector p, so that W p = 0 (force closure), and W is well conditioned.
    """
    while True:
        p = rng.uniform(0.3, 1.5, m)
        w0 = rng.normal(0.0, 0.05, (n, m))
        W = w0 - np.outer(w0 @ p, p) / (p @ p)
        s = np.linalg.svd(W, compute_uv=False)
        if s[-1] * cond_max > s[0]:
            return W


def feasible_instance(rng: np.random.Generator, t_min=SYNTH_T_MIN, t_max=SYNTH_T_MAX,
                      n: int = N_JOINTS, m: int = N_CABLES) -> tuple[np.ndarray, np.ndarray]:
    """(W, U) with U = W T* for tensions T* strictly inside the box.

    T* is drawn from a Beta(0.5, 0.5) law, often near a bound, so that the solutions of
    both objectives have active bounds.
    """
    W = random_structure(rng, n, m)
    t_star = t_min + (t_max - t_min) * (0.001 + 0.998 * rng.beta(0.5, 0.5, m))
    return W, W @ t_star


def synthetic_path(n_samples: int = 1000, seed: int = 0, t_min=5.0,
                   t_max=70.0) -> TensionInstances:
    """(W, U) along one smooth gait-like cycle sampled ``n_samples`` times.

    W(t) (3 × 4) [m]: moment arms of a few centimetres that vary smoothly with the phase,
    projected so that a positive vector p(t) stays in the null space (force closure).
    U(t) = W(t) T*(t) [N m] with smooth tensions T*(t) inside the box (to within 2.3 % of
    its span of either bound: 6.5-68.5 N in the default box), so that every instance is
    feasible and consecutive instances are close (the warm start matters).
    """
    lo = np.broadcast_to(np.asarray(t_min, float), (N_CABLES,)).copy()
    hi = np.broadcast_to(np.asarray(t_max, float), (N_CABLES,)).copy()
    rng = np.random.default_rng(seed)
    w_mean = rng.normal(0.0, 0.05, (N_JOINTS, N_CABLES))
    w_sin = rng.normal(0.0, 0.01, (N_JOINTS, N_CABLES))
    w_cos2 = rng.normal(0.0, 0.01, (N_JOINTS, N_CABLES))
    p_mean = rng.uniform(0.7, 1.3, N_CABLES)
    shift = rng.uniform(0.0, 2.0 * np.pi, N_CABLES)
    W = np.empty((n_samples, N_JOINTS, N_CABLES))
    U = np.empty((n_samples, N_JOINTS))
    for k in range(n_samples):
        phase = 2.0 * np.pi * k / n_samples
        p = p_mean * (1.0 + 0.2 * np.sin(phase + shift))
        w0 = w_mean + w_sin * np.sin(phase) + w_cos2 * np.cos(2.0 * phase)
        W[k] = w0 - np.outer(w0 @ p, p) / (p @ p)
        t_star = 0.5 * (lo + hi) + (31.0 / 65.0) * (hi - lo) * np.sin(phase + shift) ** 3
        U[k] = W[k] @ t_star
    return TensionInstances(W=W, U=U, t_min=lo, t_max=hi, t=np.arange(n_samples, dtype=float),
                            source=f"synthetic path, seed {seed}")


def infeasible_instances(seed: int = 77) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded infeasible 3 × 4 instances: U far too large (|U| = 500 N m, the first 8),
    and W without force closure (a mixed-sign null vector, so that W T = U needs a
    pushing cable, the last 6). Infeasible in the box SYNTH_T_MIN..SYNTH_T_MAX (tests/
    test_tension.py checks it); the first 8 in any box with t_max < 800 N."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(8):
        W = random_structure(rng)
        direction = rng.normal(size=N_JOINTS)
        cases.append((W, 500.0 * direction / np.linalg.norm(direction)))   # [N m]
    # Null vector (-1, 1, 1, 1)/2: mixed signs. T_0 + T_3 = 0 would need a pushing cable.
    w_mixed = np.array([[1.0, 0.0, 0.0, 1.0],
                        [0.0, 1.0, 0.0, -1.0],
                        [0.0, 0.0, 1.0, -1.0]])
    cases.append((w_mixed, np.array([0.0, 1.0, 2.0])))
    cases.append((w_mixed, np.array([-3.0, 10.0, -4.0])))
    for _ in range(4):                          # random W with a mixed-sign null vector
        p = rng.uniform(0.3, 1.5, N_CABLES) * np.array([1.0, -1.0, 1.0, 1.0])
        w0 = rng.normal(0.0, 0.05, (N_JOINTS, N_CABLES))
        W = w0 - np.outer(w0 @ p, p) / (p @ p)
        t_push = np.array([20.0, -20.0, 20.0, 20.0])                # cable 1 pushes
        cases.append((W, W @ t_push))
    return cases


def unreachable_instances(inst: TensionInstances, seed: int = 1
                          ) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(k, W_k, U) with U pushed out of what the box can produce, from a path's W_k.

    A mix of mildly infeasible instances (U moved by 1.2 to 5 times its norm; on these
    ProxSuite often runs to its iteration cap instead of reporting infeasibility) and far
    ones (|U| = 200 N m). Instances that stay feasible (by the exact closed form) are
    skipped.
    """
    rng = np.random.default_rng(seed)
    check = TensionSolver(N_JOINTS, N_CABLES, inst.t_min, inst.t_max, method="closed_form")
    out = []
    for k, (W, U) in enumerate(inst.pairs()):
        d = rng.normal(size=N_JOINTS)
        d /= np.linalg.norm(d)
        scale = (1.2, 2.0, 5.0, None)[k % 4]
        U_bad = 200.0 * d if scale is None else U + scale * np.linalg.norm(U) * d
        if not check.solve(W, U_bad).feasible:
            out.append((k, W, U_bad))
    return out
