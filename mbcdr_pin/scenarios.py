r"""Scenario presets: the runs behind ``mbcdr run --scenario NAME`` and the acceptance tests.

================  ====================================================================
name              what it runs
================  ====================================================================
``nominal``       default leg, cables and gait (2.5 s cycle), three cycles, starting on
                  the reference (winches at the compensated q_d(0)).
``convergence``   the paper's convergence case (it reports about 0.075 s): the leg
                  starts at rest 0.05 rad off the reference's start at the hip and at
                  the knee; the winches hold it there with the static pretension (tension
                  QP for the gravity load with the controller's objective,
                  :func:`~mbcdr_pin.plant.static_pretension`), so e(0) follows from the
                  geometry; 1 s.
``mass-mismatch`` plant segment masses and inertias at +20 % and at -20 % (two runs),
                  the controller keeps the nominal model; three cycles.
``disturbance``   a knee torque pulse of +5 N m (flexion) for 0.2 s in mid-swing
                  (centred at 75 % of the first cycle); two cycles.
``noise``         encoders of 4096 counts per revolution plus Gaussian noise of half a
                  count (7.7e-4 rad), rate filter at 50 Hz; three cycles.
================  ====================================================================

:func:`run_scenario` returns a list of :class:`ScenarioRun` (label, result, summary):
one run for most scenarios, two for ``mass-mismatch`` (labels ``mass+20%`` and
``mass-20%``). :func:`write_outputs` writes one run into a directory.

Settings come, by priority, from the arguments of :func:`run_scenario`, then the YAML's
``controller:`` and ``simulation:`` sections (validated here, see
:func:`controller_settings` and :func:`simulation_settings`), then the preset, then
the defaults.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .config import check_mapping
from .control import (
    PDController,
    PDGains,
    SlidingModeController,
    SMCGains,
    default_smc_gains,
)
from .control.base import Controller
from .control.smc import LAWS, SWITCHING
from .exceptions import ConfigError
from .model import CableRobot
from .plant import INTEGRATORS, Plant, scaled_robot, static_pretension
from .result import Result
from .sensors import DEFAULT_CUTOFF_HZ, Encoder
from .simulate import simulate, summarize, write_outputs
from .tension import TensionSolver

__all__ = ["SCENARIOS", "Scenario", "ScenarioRun", "controller_settings", "run_scenario",
           "simulation_settings", "write_outputs"]


@dataclass(frozen=True)
class Scenario:
    """A scenario preset.

    Attributes:
        name: the preset's name (``mbcdr run --scenario NAME``).
        description: one line.
        cycles: duration in gait cycles (used when ``duration`` is None).
        duration: duration [s], overrides ``cycles``.
        offset: initial joint offset from the reference's start {joint: [rad]}; the leg
            then starts at rest, held by the static pretension.
        mass_factors: one run per factor; the plant's masses and inertias are scaled,
            the controller's model is not.
        pulse: a joint torque pulse ``(joint, torque [N m], centre phase of the first
            cycle [-], length [s])``, or None.
        encoder: Encoder keyword arguments (resolution, noise_std, cutoff_hz, seed).
    """

    name: str
    description: str
    cycles: float = 3.0
    duration: float | None = None
    offset: Mapping[str, float] = field(default_factory=dict)
    mass_factors: tuple[float, ...] = (1.0,)
    pulse: tuple[str, float, float, float] | None = None
    encoder: Mapping[str, Any] = field(default_factory=dict)


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("nominal", "default leg, cables and gait, three cycles, starting on the "
             "reference", cycles=3.0),
    Scenario("convergence", "starts at rest 0.05 rad off the reference at the hip and the "
             "knee, winches pretensioned there; 1 s", duration=1.0,
             offset={"hip": 0.05, "knee": 0.05}),
    Scenario("mass-mismatch", "plant masses and inertias +20 % and -20 % (two runs), "
             "controller nominal", cycles=3.0, mass_factors=(1.2, 0.8)),
    Scenario("disturbance", "knee torque pulse of 5 N m for 0.2 s in mid-swing", cycles=2.0,
             pulse=("knee", 5.0, 0.75, 0.2)),
    Scenario("noise", "encoders of 4096 counts/rev plus noise, rate filter at 50 Hz",
             cycles=3.0, encoder={"resolution": 4096,
                                  "noise_std": 0.5 * 2.0 * math.pi / 4096,
                                  "cutoff_hz": 50.0, "seed": 1}),
)}


class ScenarioRun(NamedTuple):
    """One run of a scenario: ``label, result, summary = run``."""

    label: str
    result: Result
    summary: dict


# --------------------------------------------------------------------------------------
# The YAML sections
# --------------------------------------------------------------------------------------
_CONTROLLER_KEYS = ("type", "switching", "law", "stretch_compensation", "objective",
                    "lambda", "K", "beta", "phi", "kp", "kd")
_SIMULATION_KEYS = ("duration", "dt_control", "dt_plant", "integrator", "encoder")
_ENCODER_KEYS = ("resolution", "noise_std", "cutoff_hz", "seed")


def controller_settings(raw: Any, m: int, *, file: str | Path | None = None,
                        key: str = "controller") -> dict[str, Any]:
    """Validate the YAML ``controller:`` section.

    Keys: ``type`` (``smc`` or ``pd``), ``switching`` (``sat``, ``sign``), ``law``
    (``corrected``, ``paper``), ``stretch_compensation`` (bool), ``objective``
    (``min_norm``, ``mid_range``), the SMC gains ``lambda``, ``K``, ``beta``, ``phi`` and
    the PD gains ``kp``, ``kd`` (a number or m numbers each).

    Returns:
        A dict with the keys present: ``type``, ``switching``, ``law``,
        ``stretch_compensation``, ``objective``, ``smc_gains`` (:class:`SMCGains`) and
        ``pd_gains`` (:class:`PDGains`, only if kp or kd is given).

    Raises:
        ConfigError: naming ``controller.<key>``.
    """
    raw = check_mapping(raw, _CONTROLLER_KEYS, file=file, key=key)
    out: dict[str, Any] = {}
    choices = {"type": ("smc", "pd"), "switching": SWITCHING, "law": LAWS,
               "objective": ("min_norm", "mid_range")}
    for k, allowed in choices.items():
        if k in raw:
            if raw[k] not in allowed:
                raise ConfigError(f"must be one of {', '.join(allowed)}", file=file,
                                  key=f"{key}.{k}", value=raw[k])
            out[k] = raw[k]
    if "stretch_compensation" in raw:
        if not isinstance(raw["stretch_compensation"], bool):
            raise ConfigError("must be true or false", file=file,
                              key=f"{key}.stretch_compensation",
                              value=raw["stretch_compensation"])
        out["stretch_compensation"] = raw["stretch_compensation"]
    others = [k for k in _CONTROLLER_KEYS if k not in SMCGains.KEYS]
    if any(k in raw for k in SMCGains.KEYS):
        out["smc_gains"] = SMCGains.from_mapping(raw, m=m, file=file, key=key, ignore=others)
    if "kp" in raw or "kd" in raw:
        out["pd_gains"] = PDGains.from_mapping(
            raw, m=m, file=file, key=key,
            ignore=[k for k in _CONTROLLER_KEYS if k not in PDGains.KEYS])
    return out


def simulation_settings(raw: Any, *, file: str | Path | None = None,
                        key: str = "simulation") -> dict[str, Any]:
    """Validate the YAML ``simulation:`` section.

    Keys: ``duration`` [s], ``dt_control`` [s], ``dt_plant`` [s] (numbers > 0),
    ``integrator`` (``verlet``, ``rk4``, ``euler``) and ``encoder`` (a mapping of
    ``resolution`` [counts/rev or null], ``noise_std`` [rad], ``cutoff_hz`` [Hz or null],
    ``seed``).

    Raises:
        ConfigError: naming ``simulation.<key>``.
    """
    raw = check_mapping(raw, _SIMULATION_KEYS, file=file, key=key)
    out: dict[str, Any] = {}
    for k, v in raw.items():
        if k in ("duration", "dt_control", "dt_plant"):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not \
                    math.isfinite(v) or v <= 0:
                raise ConfigError("must be a number > 0 [s]", file=file, key=f"{key}.{k}",
                                  value=v)
            out[k] = float(v)
        elif k == "integrator":
            if v not in INTEGRATORS:
                raise ConfigError(f"must be one of {', '.join(INTEGRATORS)}", file=file,
                                  key=f"{key}.{k}", value=v)
            out[k] = v
        else:
            enc = dict(check_mapping(v, _ENCODER_KEYS, file=file, key=f"{key}.encoder"))
            try:
                Encoder(1, **enc)
            except ConfigError as exc:
                raise ConfigError(exc.reason, file=file, key=exc.key, value=exc.value) from exc
            out["encoder"] = enc
    return out


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------
def _resolve_scenario(name_or_scenario: str | Scenario) -> Scenario:
    if isinstance(name_or_scenario, Scenario):
        return name_or_scenario
    if name_or_scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario (choose from: {', '.join(SCENARIOS)})",
                          key="--scenario", value=name_or_scenario)
    return SCENARIOS[name_or_scenario]


def _pulse(n: int, index: int, torque: float, t0: float, t1: float
           ) -> Callable[[float], np.ndarray]:
    on = np.zeros(n)
    on[index] = torque
    off = np.zeros(n)

    def tau_ext(t: float) -> np.ndarray:
        return on if t0 <= t < t1 else off

    return tau_ext


def _trajectory(robot: CableRobot, trajectory: Any):
    from .trajectory import GaitSpec, JointTrajectory, default_trajectory, load_trajectory

    if trajectory is None:
        return default_trajectory(robot, GaitSpec(period=2.5))
    if isinstance(trajectory, JointTrajectory):
        return trajectory
    if isinstance(trajectory, (str, Path)):
        return load_trajectory(trajectory, robot)
    raise ConfigError("expected a trajectory file or a JointTrajectory", key="--trajectory",
                      value=repr(trajectory))


def sampled_reference(robot: CableRobot, traj: Any, K: int, dt: float) -> Any:
    """The reference at the ticks ``k dt``, k = 0..K-1.

    A periodic trajectory whose period is a whole number of ticks is built for one
    period and repeated: the samples agree with a direct evaluation to rounding (about
    1e-11 in the winch accelerations, from wrapping t into the cycle), and the set-up of
    a three-cycle run is three times shorter.
    """
    from dataclasses import fields

    from .trajectory import Reference, build_reference

    period = getattr(traj, "period", None)
    n_per = None if period is None else period / dt
    if n_per is None or abs(n_per - round(n_per)) > 1e-9 * n_per or round(n_per) >= K:
        return build_reference(robot, traj, np.arange(K) * dt)
    n_per = int(round(n_per))
    one = build_reference(robot, traj, np.arange(n_per) * dt)
    reps = -(-K // n_per)
    out = {}
    for f in fields(Reference):
        a = getattr(one, f.name)
        if f.name == "t":
            out["t"] = np.arange(K) * dt
        else:
            out[f.name] = np.ascontiguousarray(np.concatenate([a] * reps, axis=0)[:K])
    return Reference(**out)


def make_controller(kind: str, robot: CableRobot, reference: Any, *,
                    gains: SMCGains | PDGains | Mapping[str, Any] | None = None,
                    settings: Mapping[str, Any] | None = None,
                    dt_control: float = 1e-3) -> Controller:
    """Build the ``smc`` or ``pd`` controller with the YAML settings and given gains."""
    settings = dict(settings or {})
    m = robot.n_cables
    if kind not in ("smc", "pd"):
        raise ConfigError("must be 'smc' or 'pd'", key="--controller", value=kind)
    solver = TensionSolver(robot.n_dof, m, robot.t_min, robot.t_max,
                           objective=settings.get("objective", "mid_range"), method="auto")
    comp = settings.get("stretch_compensation", True)
    if kind == "smc":
        if isinstance(gains, Mapping):
            gains = SMCGains.from_mapping(
                gains, m=m, key="gains",
                defaults=settings.get("smc_gains", default_smc_gains(m, dt_control)))
        g = gains if gains is not None else settings.get(
            "smc_gains", default_smc_gains(m, dt_control))
        if not isinstance(g, SMCGains):
            raise ConfigError("SMC gains must be SMCGains or a mapping", key="gains",
                              value=type(g).__name__)
        return SlidingModeController(robot, reference, g,
                                     switching=settings.get("switching", "sat"),
                                     law=settings.get("law", "corrected"),
                                     stretch_compensation=comp, tension_solver=solver)
    if isinstance(gains, Mapping):
        gains = PDGains.from_mapping(gains, m=m, key="gains",
                                     defaults=settings.get("pd_gains"))
    g = gains if gains is not None else settings.get("pd_gains")
    if g is not None and not isinstance(g, PDGains):
        raise ConfigError("PD gains must be PDGains or a mapping", key="gains",
                          value=type(g).__name__)
    return PDController(robot, reference, g, stretch_compensation=comp, tension_solver=solver)


def run_scenario(name_or_scenario: str | Scenario, *, cables: str | Path | None = None,
                 urdf: str | Path | None = None, trajectory: Any = None,
                 duration: float | None = None, controller: str | None = None,
                 gains: SMCGains | PDGains | Mapping[str, Any] | None = None,
                 progress: bool = False, robot: CableRobot | None = None,
                 dt_control: float | None = None, dt_plant: float | None = None,
                 switching: str | None = None, stretch_compensation: bool | None = None,
                 objective: str | None = None) -> list[ScenarioRun]:
    """Run a scenario preset and summarise it.

    Args:
        name_or_scenario: a name of :data:`SCENARIOS` or a :class:`Scenario`.
        cables: the cable layout YAML (default: the shipped ``cables.yaml``).
        urdf: the URDF (default: the YAML's ``robot:``).
        trajectory: None (the default gait, 2.5 s cycle), a joint or foot CSV path, or a
            :class:`~mbcdr_pin.trajectory.JointTrajectory`.
        duration: simulated time [s] (default: the YAML's, else the preset's).
        controller: ``"smc"`` or ``"pd"`` (default: the YAML's ``controller.type``, else
            ``"smc"``).
        gains: :class:`SMCGains` / :class:`PDGains`, or a mapping with the YAML keys
            (``lambda``, ``K``, ``beta``, ``phi`` / ``kp``, ``kd``).
        progress: tqdm progress bar on stderr.
        robot: an already built robot (then ``cables`` and ``urdf`` are ignored).
        dt_control, dt_plant: override the steps [s].
        switching: override the SMC switching (``sat``, ``sign``).
        stretch_compensation: override the stretch compensation.
        objective: override the tension QP's objective (``mid_range``, ``min_norm``).

    Returns:
        One :class:`ScenarioRun` per run (two for ``mass-mismatch``).

    Raises:
        ConfigError: an unknown scenario (naming ``--scenario``), a duration <= 0
            (naming ``--duration``), bad gains or YAML sections (naming the key).
    """
    sc = _resolve_scenario(name_or_scenario)
    if duration is not None and (isinstance(duration, bool) or not isinstance(
            duration, (int, float)) or not math.isfinite(duration) or duration <= 0):
        raise ConfigError("must be a number of seconds > 0", key="--duration", value=duration)
    if robot is None:
        from .resources import default_cables

        robot = CableRobot.from_files(urdf, cables if cables is not None else default_cables())
    file = robot.config.file
    m, n = robot.n_cables, robot.n_dof
    cset = controller_settings(robot.config.extra.get("controller"), m, file=file)
    sset = simulation_settings(robot.config.extra.get("simulation"), file=file)
    if switching is not None:
        cset["switching"] = switching
    if stretch_compensation is not None:
        cset["stretch_compensation"] = bool(stretch_compensation)
    if objective is not None:
        if objective not in ("min_norm", "mid_range"):
            raise ConfigError("must be 'min_norm' or 'mid_range'", key="objective",
                              value=objective)
        cset["objective"] = objective
    kind = controller if controller is not None else cset.get("type", "smc")
    dtc = dt_control if dt_control is not None else sset.get("dt_control", 1e-3)
    dtp = dt_plant if dt_plant is not None else sset.get("dt_plant", 5e-4)
    traj = _trajectory(robot, trajectory)
    period = traj.period if traj.period is not None else traj.duration
    dur = duration if duration is not None else sset.get(
        "duration", sc.duration if sc.duration is not None else sc.cycles * period)
    K = int(round(dur / dtc)) + 1

    reference = sampled_reference(robot, traj, K, dtc)
    ctrl = make_controller(kind, robot, reference, gains=gains, settings=cset,
                           dt_control=dtc)
    enc_kw = dict(sc.encoder)
    enc_kw.update(sset.get("encoder", {}))
    enc_kw.setdefault("cutoff_hz", DEFAULT_CUTOFF_HZ)

    # Initial state.
    x0 = None
    if sc.offset:
        theta0 = np.array(reference.theta[0], dtype=float)
        for joint, d in sc.offset.items():
            if joint not in robot.joint_names:
                raise ConfigError(f"the robot has no joint '{joint}' "
                                  f"(joints: {', '.join(robot.joint_names)})",
                                  key=f"scenario.{sc.name}.offset", value=joint)
            theta0[robot.joint_names.index(joint)] += d
        # The static load at theta0, distributed as the controller distributes its loads.
        q0, _, _ = static_pretension(robot, theta0, solver=TensionSolver(
            n, m, robot.t_min, robot.t_max, objective=cset.get("objective", "mid_range"),
            method="auto"))
        x0 = np.concatenate([theta0, np.zeros(n), q0, np.zeros(m)])

    tau_ext = None
    if sc.pulse is not None:
        joint, torque, phase, length = sc.pulse
        if joint not in robot.joint_names:
            raise ConfigError(f"the robot has no joint '{joint}'",
                              key=f"scenario.{sc.name}.pulse", value=joint)
        centre = phase * period
        tau_ext = _pulse(n, robot.joint_names.index(joint), torque, centre - 0.5 * length,
                         centre + 0.5 * length)

    runs: list[ScenarioRun] = []
    for factor in sc.mass_factors:
        plant_robot = robot if factor == 1.0 else scaled_robot(robot, factor)
        plant = Plant(plant_robot, dt=dtp, integrator=sset.get("integrator", "verlet"),
                      tau_ext=tau_ext)
        label = sc.name if len(sc.mass_factors) == 1 else \
            f"mass{(factor - 1.0) * 100:+.0f}%"
        encoder = Encoder(m, **enc_kw)
        meta = {"scenario": sc.name, "run": label, "mass_factor": factor,
                "trajectory": None if not isinstance(trajectory, (str, Path))
                else str(trajectory), "period": period}
        if sc.pulse is not None:
            meta["pulse"] = {"joint": sc.pulse[0], "torque_nm": sc.pulse[1],
                             "start_s": centre - 0.5 * sc.pulse[3],
                             "end_s": centre + 0.5 * sc.pulse[3]}
        res = simulate(robot, reference, ctrl, plant, duration=dur, dt_control=dtc,
                       x0=x0, encoder=encoder, progress=progress, meta=meta)
        runs.append(ScenarioRun(label, res, summarize(res)))
    return runs


def with_overrides(sc: Scenario, **changes: Any) -> Scenario:
    """A copy of a preset with some fields changed (``dataclasses.replace``)."""
    return replace(sc, **changes)


def scenario_names() -> Sequence[str]:
    """The preset names, for ``--scenario`` choices."""
    return tuple(SCENARIOS)
