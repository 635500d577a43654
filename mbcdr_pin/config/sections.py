"""The optional sections of the cable file, validated into frozen dataclasses.

Every section is checked here, where the file is read; the layers above trust the
result. A field that the file does not set is ``None``, so that the run options can be
merged in one place, command line > YAML > preset > defaults
(:func:`mbcdr_pin.sim.options.merge_options`).

=================  =====================================================================
section            keys
=================  =====================================================================
``task``           ``type`` (``excursion`` | ``gait`` | ``trajectory``), ``file`` (for
                   ``trajectory``, relative to the cable file), ``period`` [s],
                   ``amplitude`` [-] (excursion: fraction of each joint's range, default
                   0.2; gait: scale of the normative angles, default 1)
``floor``          a height [m] along the up direction (against gravity), or ``auto``
                   (:data:`FLOOR_CLEARANCE` below the limb's lowest point at home)
``end_effector``   ``{frame: NAME}``: the frame whose path is reported and plotted
``roles``          ``{hip: JOINT, knee: JOINT, ankle: JOINT}``: the leg presets
``controller``     ``type``, ``switching``, ``law``, ``stretch_compensation``,
                   ``objective``, gains ``lambda``, ``K``, ``beta``, ``phi``, ``kp``,
                   ``kd`` (one number, or one per winch)
``simulation``     ``duration``, ``dt_control``, ``dt_plant`` [s], ``integrator``,
                   ``encoder`` {``resolution``, ``noise_std``, ``cutoff_hz``, ``seed``}
``scenarios``      ``convergence: {offset: {JOINT: value}}``,
                   ``disturbance: {joint, torque, phase, length}``
=================  =====================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from .leg_roles import LEG_ROLES
from .validators import Reader

#: Task types: a smooth periodic joint motion around home (the default), the leg's
#: normative gait (needs ``roles``), or a joint-trajectory file.
TASK_TYPES: Final = ("excursion", "gait", "trajectory")
#: Default excursion: this fraction of each joint's range, either way from home [-].
EXCURSION_AMPLITUDE: Final = 0.2
#: Default period of the excursion and of the gait cycle [s].
DEFAULT_PERIOD: Final = 2.5

#: ``floor: auto`` puts the floor this far below the limb's lowest point at home [m]
#: (the patient generator puts the heel 5 cm above z = 0 with the leg straight).
FLOOR_CLEARANCE: Final = 0.05

CONTROLLERS: Final = ("smc", "pd")
SWITCHING: Final = ("sat", "sign")
LAWS: Final = ("corrected", "paper")
OBJECTIVES: Final = ("mid_range", "min_norm")
INTEGRATORS: Final = ("verlet", "rk4", "euler")

#: Gains by controller: YAML key -> (strictly positive?, documented upper bound, unit).
SMC_GAINS: Final = {"lambda": (True, 1e4, "1/s"), "K": (True, 1e7, "rad/s^2"),
                    "beta": (False, 1e4, "1/s"), "phi": (True, 1e6, "rad/s")}
PD_GAINS: Final = {"kp": (True, 1e4, "N m/rad"), "kd": (False, 1e3, "N m s/rad")}
GAINS: Final = {"smc": SMC_GAINS, "pd": PD_GAINS}

#: Documented ranges of the time steps and the duration [s].
DT_CONTROL_RANGE: Final = (1e-5, 0.1)
DT_PLANT_RANGE: Final = (1e-6, 0.01)
DURATION_MAX: Final = 86400.0
ENCODER_RESOLUTION_MAX: Final = 1 << 30
CUTOFF_HZ_MAX: Final = 1e5


@dataclass(frozen=True)
class TaskConfig:
    """What motion the robot performs (``task:``); ``None`` fields take the defaults."""

    type: str = "excursion"
    file: Path | None = None
    period: float | None = None
    amplitude: float | None = None
    explicit: bool = False  # False: no task section, the default excursion


@dataclass(frozen=True)
class EndEffectorConfig:
    """The frame whose path is reported in the result and plotted (``end_effector:``)."""

    frame: str


@dataclass(frozen=True)
class ControllerConfig:
    """The ``controller:`` section (``None``: not set in the file)."""

    type: str | None = None
    switching: str | None = None
    law: str | None = None
    stretch_compensation: bool | None = None
    objective: str | None = None
    gains: Mapping[str, np.ndarray] = field(default_factory=dict)  # YAML key -> (m,)


@dataclass(frozen=True)
class EncoderConfig:
    """The ``simulation.encoder`` section (``None``: not set)."""

    resolution: int | None = None
    noise_std: float | None = None
    cutoff_hz: float | None = None
    seed: int | None = None
    given: tuple[str, ...] = ()  # the keys the file sets (``cutoff_hz: null`` is a value)


@dataclass(frozen=True)
class SimulationConfig:
    """The ``simulation:`` section (``None``: not set)."""

    duration: float | None = None
    dt_control: float | None = None
    dt_plant: float | None = None
    integrator: str | None = None
    encoder: EncoderConfig = field(default_factory=EncoderConfig)


@dataclass(frozen=True)
class DisturbanceConfig:
    """A joint torque pulse: joint, torque [N m or N], centre phase [-], length [s]."""

    joint: str | None = None
    torque: float | None = None
    phase: float | None = None
    length: float | None = None


@dataclass(frozen=True)
class ScenarioConfig:
    """The ``scenarios:`` section: per-scenario settings (``None``: the defaults)."""

    convergence_offset: Mapping[str, float] | None = None
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)


# --------------------------------------------------------------------------------------
def parse_task(rd: Reader, raw: Any, base: Path) -> TaskConfig:
    m = rd.mapping(raw, "task", ("type",), ("file", "period", "amplitude"))
    kind = rd.choice(m["type"], "task.type", TASK_TYPES)
    file = None
    if kind == "trajectory":
        if "file" not in m:
            raise rd.fail("missing key 'file' (a trajectory task needs its file)", "task.file")
        p = Path(rd.string(m["file"], "task.file"))
        file = p if p.is_absolute() else (base / p)
        if not file.is_file():
            raise rd.fail("trajectory file not found", "task.file", str(file))
        file = file.resolve()
        for k in ("period", "amplitude"):
            if k in m:
                raise rd.fail("a trajectory task takes its times from the file", f"task.{k}",
                              m[k])
    elif "file" in m:
        raise rd.fail(f"'file' goes with type 'trajectory', not '{kind}'", "task.file",
                      m["file"])
    period = rd.positive(m["period"], "task.period", unit="s", hi=3600.0) \
        if "period" in m else None
    amplitude = None
    if "amplitude" in m:
        hi = 0.5 if kind == "excursion" else 1.5
        amplitude = rd.number(m["amplitude"], "task.amplitude", lo=0.0, lo_open=True, hi=hi)
    return TaskConfig(type=kind, file=file, period=period, amplitude=amplitude, explicit=True)


def parse_floor(rd: Reader, raw: Any) -> float | str | None:
    if raw is None:
        return None
    if raw == "auto":
        return "auto"
    if isinstance(raw, str):
        raise rd.fail("expected a height [m] or 'auto'", "floor", raw)
    return rd.number(raw, "floor", unit="m")


def parse_end_effector(rd: Reader, raw: Any) -> EndEffectorConfig:
    m = rd.mapping(raw, "end_effector", ("frame",))
    return EndEffectorConfig(frame=rd.string(m["frame"], "end_effector.frame"))


def parse_roles(rd: Reader, raw: Any, joints: Sequence[str]) -> Mapping[str, str]:
    m = rd.mapping(raw, "roles", (), LEG_ROLES)
    out: dict[str, str] = {}
    for role in LEG_ROLES:
        if role in m:
            j = rd.string(m[role], f"roles.{role}")
            if j not in joints:
                raise rd.fail(f"not a driven joint (joints: {', '.join(joints)})",
                              f"roles.{role}", j)
            if j in out.values():
                raise rd.fail("a joint can play one role only", f"roles.{role}", j)
            out[role] = j
    return out


def parse_controller(rd: Reader, raw: Any, m: int) -> ControllerConfig:
    keys = ("type", "switching", "law", "stretch_compensation", "objective",
            *SMC_GAINS, *PD_GAINS)
    s = rd.mapping(raw, "controller", (), keys)
    choices = {"type": CONTROLLERS, "switching": SWITCHING, "law": LAWS,
               "objective": OBJECTIVES}
    vals: dict[str, Any] = {k: rd.choice(s[k], f"controller.{k}", c)
                            for k, c in choices.items() if k in s}
    if "stretch_compensation" in s:
        vals["stretch_compensation"] = rd.boolean(s["stretch_compensation"],
                                                  "controller.stretch_compensation")
    gains = {}
    for table in (SMC_GAINS, PD_GAINS):
        for k, (strict, hi, unit) in table.items():
            if k in s:
                gains[k] = gain_vector(rd, s[k], m, f"controller.{k}", strict, hi, unit)
    return ControllerConfig(gains=gains, **vals)


def gain_vector(rd: Reader, value: Any, m: int, key: str, strict: bool, hi: float,
                unit: str) -> np.ndarray:
    """One gain: a number or m numbers, > 0 (or >= 0), at most the documented bound."""
    arr = rd.per_item(value, m, key, strict_positive=strict)
    for i, v in enumerate(arr):
        if v > hi:
            raise rd.fail(f"must be <= {hi:g} {unit}", key if arr.size == 1 or not
                          isinstance(value, Sequence) else f"{key}[{i}]", float(v))
    return arr


def parse_encoder(rd: Reader, raw: Any, key: str = "simulation.encoder") -> EncoderConfig:
    s = rd.mapping(raw, key, (), ("resolution", "noise_std", "cutoff_hz", "seed"))
    res = None if s.get("resolution") is None else rd.integer(
        s["resolution"], f"{key}.resolution", lo=1, hi=ENCODER_RESOLUTION_MAX)
    noise = None if "noise_std" not in s else rd.nonnegative(s["noise_std"],
                                                             f"{key}.noise_std", unit="rad")
    cutoff = None if s.get("cutoff_hz") is None else rd.positive(
        s["cutoff_hz"], f"{key}.cutoff_hz", unit="Hz", hi=CUTOFF_HZ_MAX)
    seed = None if "seed" not in s else rd.integer(s["seed"], f"{key}.seed", lo=0,
                                                   hi=2**63 - 1)
    return EncoderConfig(resolution=res, noise_std=noise, cutoff_hz=cutoff, seed=seed,
                         given=tuple(s))


def parse_simulation(rd: Reader, raw: Any) -> SimulationConfig:
    s = rd.mapping(raw, "simulation", (),
                   ("duration", "dt_control", "dt_plant", "integrator", "encoder"))
    vals: dict[str, Any] = {}
    if "duration" in s:
        vals["duration"] = rd.positive(s["duration"], "simulation.duration", unit="s",
                                       hi=DURATION_MAX)
    for k, (lo, hi) in (("dt_control", DT_CONTROL_RANGE), ("dt_plant", DT_PLANT_RANGE)):
        if k in s:
            vals[k] = rd.number(s[k], f"simulation.{k}", lo=lo, hi=hi, unit="s")
    if "integrator" in s:
        vals["integrator"] = rd.choice(s["integrator"], "simulation.integrator", INTEGRATORS)
    if "encoder" in s:
        vals["encoder"] = parse_encoder(rd, s["encoder"])
    return SimulationConfig(**vals)


def parse_scenarios(rd: Reader, raw: Any, joints: Sequence[str]) -> ScenarioConfig:
    s = rd.mapping(raw, "scenarios", (), ("convergence", "disturbance"))

    def joint(value: Any, key: str) -> str:
        j = rd.string(value, key)
        if j not in joints:
            raise rd.fail(f"not a driven joint (joints: {', '.join(joints)})", key, j)
        return j

    offset = None
    if "convergence" in s:
        c = rd.mapping(s["convergence"], "scenarios.convergence", ("offset",))
        o = rd.mapping(c["offset"], "scenarios.convergence.offset", (), tuple(joints))
        if not o:
            raise rd.fail("name at least one joint", "scenarios.convergence.offset", dict(o))
        offset = {joint(k, f"scenarios.convergence.offset.{k}"):
                  rd.number(v, f"scenarios.convergence.offset.{k}") for k, v in o.items()}
    dist = DisturbanceConfig()
    if "disturbance" in s:
        key = "scenarios.disturbance"
        d = rd.mapping(s["disturbance"], key, (), ("joint", "torque", "phase", "length"))
        dist = DisturbanceConfig(
            joint=joint(d["joint"], f"{key}.joint") if "joint" in d else None,
            torque=rd.number(d["torque"], f"{key}.torque") if "torque" in d else None,
            phase=rd.number(d["phase"], f"{key}.phase", lo=0.0, hi=100.0)
            if "phase" in d else None,
            length=rd.positive(d["length"], f"{key}.length", unit="s", hi=3600.0)
            if "length" in d else None)
    return ScenarioConfig(convergence_offset=offset, disturbance=dist)
