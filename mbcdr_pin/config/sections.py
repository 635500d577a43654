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
                   0.2; gait: scale of the normative angles, default 1); any type:
                   ``speed`` [-] (time scale), ``repeat`` (cycles a run plays); a file:
                   ``map``, ``side``, ``filter_hz`` [Hz] or ``filter: false``, ``cycle``,
                   ``out_of_range`` (:class:`MotionOptions`)
``floor``          a height [m] along the up direction (against gravity), or ``auto``
                   (:data:`FLOOR_CLEARANCE` below the limb's lowest point at home)
``end_effector``   ``{frame: NAME}``: the frame whose path is reported and plotted
``roles``          ``{hip: JOINT, knee: JOINT, ankle: JOINT}``: the leg presets
``controller``     ``type`` (a declared controller, :data:`~mbcdr_pin.variants.
                   CONTROLLERS`), ``switching``, ``law``, ``stretch_compensation``,
                   ``objective`` (:data:`~mbcdr_pin.variants.OBJECTIVES`), and the keys the
                   controllers declare (their gains and settings, with types, units and
                   ranges: ``markdown_table(CONTROLLERS)``)
``simulation``     ``duration``, ``dt_control``, ``dt_plant`` [s], ``integrator``,
                   ``encoder`` {``resolution``, ``noise_std``, ``cutoff_hz``, ``seed``},
                   ``load_cell`` {``noise_std``, ``bias``, ``cutoff_hz``, ``resolution``
                   [N, N, Hz, N], ``seed``}
``scenarios``      ``convergence: {offset: {JOINT: value}}``,
                   ``disturbance: {joint, torque, phase, length}``, and per declared
                   fault (:data:`~mbcdr_pin.variants.FAULTS`) the keys it declares
                   (``time``, ``cable``, ``size``)
=================  =====================================================================
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Final

import numpy as np

from .. import variants
from ..exceptions import ConfigError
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

SWITCHING: Final = ("sat", "sign")
LAWS: Final = ("corrected", "paper")
INTEGRATORS: Final = ("verlet", "rk4", "euler")

#: Generated from the registries (:mod:`mbcdr_pin.variants`), read live: ``CONTROLLERS``
#: (the controllers' names), ``BASELINE`` (the controller ``--compare`` runs beside each
#: one), ``OBJECTIVES`` (the tension objectives), ``GAINS`` (by controller, the keys it
#: reads from the ``controller:`` section besides its type: key -> (strictly positive?,
#: documented upper bound, unit)), ``FAULT_KEYS`` (the fault scenarios and the keys each
#: one takes).
_GENERATED = ("BASELINE", "CONTROLLERS", "FAULT_KEYS", "GAINS", "OBJECTIVES")


def __getattr__(name: str) -> Any:
    if name == "CONTROLLERS":
        return variants.CONTROLLERS.names()
    if name == "BASELINE":
        return {c.name: c.baseline for c in variants.CONTROLLERS}
    if name == "OBJECTIVES":
        return variants.OBJECTIVES.names()
    if name == "GAINS":
        return {c.name: {k.name: (k.lo_open, k.range[1], k.unit) for k in c.keys}
                for c in variants.CONTROLLERS}
    if name == "FAULT_KEYS":
        return {f.name: f.key_names for f in variants.FAULTS}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    motion: MotionOptions = field(default_factory=lambda: MotionOptions())


#: Cycle choices besides an explicit window ``[t0, t1]`` [s].
CYCLE_CHOICES: Final = ("auto", "all")
OUT_OF_RANGE: Final = ("refuse", "clip")
SIDES: Final = ("right", "left")
#: Largest ``speed`` factor and ``repeat`` count accepted.
SPEED_MAX: Final = 10.0
REPEAT_MAX: Final = 100_000
#: ``map`` entries: ``joint: column`` or ``joint: -column`` (the sign flips the column).
_MAP_COLUMN = re.compile(r"^-?\s*[^\s,=-][^,=]*$")


@dataclass(frozen=True)
class MotionOptions:
    """How a recorded motion is read and prepared (``None``: not set, the default).

    The cable file's ``task:`` keys and the command line's flags
    (:func:`~mbcdr_pin.cli.common.add_robot_args`) fill it; the flags win
    (:meth:`over`). :mod:`mbcdr_pin.plan.motion_prep` gives the defaults.

    Attributes:
        map: a built-in map's name, or ``{joint: "[-]column"}``.
        side: ``right`` or ``left`` (with a built-in map).
        filter_hz: low-pass cutoff [Hz]; ``False``: no filter.
        cycle: ``auto``, ``all`` or ``(t0, t1)`` [s] in the file's time.
        speed: time scale of the motion [-] (0.5: half as fast).
        repeat: cycles a run plays (instead of the scenario's).
        out_of_range: ``refuse`` or ``clip`` samples outside the joint limits.
    """

    map: str | Mapping[str, str] | None = None
    side: str | None = None
    filter_hz: float | bool | None = None
    cycle: str | tuple[float, float] | None = None
    speed: float | None = None
    repeat: int | None = None
    out_of_range: str | None = None

    def over(self, base: MotionOptions) -> MotionOptions:
        """These options, with ``base``'s where these are not set."""
        return MotionOptions(**{f.name: getattr(base, f.name) if getattr(self, f.name) is None
                                else getattr(self, f.name) for f in fields(self)})

    def given(self) -> tuple[str, ...]:
        """The names of the options that are set."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) is not None)

    def describe(self) -> dict[str, Any]:
        """JSON-ready (the set options only)."""
        out: dict[str, Any] = {}
        for name in self.given():
            v = getattr(self, name)
            out[name] = dict(v) if isinstance(v, Mapping) else list(v) \
                if isinstance(v, tuple) else v
        return out


#: The keys of ``task:`` that prepare a file (``speed`` and ``repeat`` apply to any task).
FILE_MOTION_KEYS: Final = ("map", "side", "filter_hz", "filter", "cycle", "out_of_range")
ANY_MOTION_KEYS: Final = ("speed", "repeat")


def parse_map(rd: Reader, value: Any, key: str, joints: Sequence[str]) -> str | dict[str, str]:
    """``map``: a built-in map's name, or ``{joint: "[-]column"}`` for driven joints."""
    if isinstance(value, str):
        return rd.string(value, key).strip()
    m = rd.mapping(value, key, (), tuple(joints) if joints else tuple(
        str(k) for k in (value if isinstance(value, Mapping) else {})))
    if not m:
        raise rd.fail("name at least one joint", key, dict(m))
    out: dict[str, str] = {}
    for j, col in m.items():
        c = rd.string(col, f"{key}.{j}").strip()
        if not _MAP_COLUMN.match(c):
            raise rd.fail("expected a column name, or -name to flip its sign", f"{key}.{j}", c)
        out[str(j)] = c.replace(" ", "") if c.startswith("-") else c
    return out


def parse_cycle(rd: Reader, value: Any, key: str) -> str | tuple[float, float]:
    """``cycle``: ``auto``, ``all`` or ``[t0, t1]`` [s] with t0 < t1."""
    if isinstance(value, str):
        return rd.choice(value, key, CYCLE_CHOICES)
    pair = rd.vector(value, key, 2)
    if not pair[1] > pair[0]:
        raise rd.fail("expected [t0, t1] with t0 < t1 [s]", key, [float(v) for v in pair])
    return float(pair[0]), float(pair[1])


def parse_motion(rd: Reader, m: Mapping[str, Any], kind: str,
                 joints: Sequence[str] = ()) -> MotionOptions:
    """The motion keys of ``task:`` (``m``, already checked for unknown keys)."""
    if kind != "trajectory":
        for k in FILE_MOTION_KEYS:
            if k in m:
                raise rd.fail(f"'{k}' prepares a trajectory file; the task type is '{kind}'",
                              f"task.{k}", m[k])
    vals: dict[str, Any] = {}
    if "map" in m:
        vals["map"] = parse_map(rd, m["map"], "task.map", joints)
    if "side" in m:
        vals["side"] = rd.choice(m["side"], "task.side", SIDES)
    if "filter" in m and "filter_hz" in m:
        raise rd.fail("set filter_hz (a cutoff) or filter: false, not both", "task.filter",
                      m["filter"])
    if "filter" in m:
        if rd.boolean(m["filter"], "task.filter"):
            raise rd.fail("filter: true is the default; set filter_hz for another cutoff",
                          "task.filter", True)
        vals["filter_hz"] = False
    if "filter_hz" in m:
        vals["filter_hz"] = rd.positive(m["filter_hz"], "task.filter_hz", unit="Hz",
                                        hi=CUTOFF_HZ_MAX)
    if "cycle" in m:
        vals["cycle"] = parse_cycle(rd, m["cycle"], "task.cycle")
    if "speed" in m:
        vals["speed"] = rd.positive(m["speed"], "task.speed", hi=SPEED_MAX)
    if "repeat" in m:
        vals["repeat"] = rd.integer(m["repeat"], "task.repeat", lo=1, hi=REPEAT_MAX)
    if "out_of_range" in m:
        vals["out_of_range"] = rd.choice(m["out_of_range"], "task.out_of_range", OUT_OF_RANGE)
    return MotionOptions(**vals)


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
class LoadCellConfig:
    """The ``simulation.load_cell`` section (``None``: not set)."""

    noise_std: float | None = None
    bias: float | np.ndarray | None = None
    cutoff_hz: float | None = None
    resolution: float | None = None
    seed: int | None = None
    given: tuple[str, ...] = ()  # the keys the file sets (``null`` is a value)


@dataclass(frozen=True)
class SimulationConfig:
    """The ``simulation:`` section (``None``: not set)."""

    duration: float | None = None
    dt_control: float | None = None
    dt_plant: float | None = None
    integrator: str | None = None
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    load_cell: LoadCellConfig = field(default_factory=LoadCellConfig)


@dataclass(frozen=True)
class DisturbanceConfig:
    """A joint torque pulse: joint, torque [N m or N], centre phase [-], length [s]."""

    joint: str | None = None
    torque: float | None = None
    phase: float | None = None
    length: float | None = None


@dataclass(frozen=True)
class FaultConfig:
    """A fault scenario's settings: its time [s], its cable (name), and its size (the
    glitch [rad], the bias [N], the overspeed factor [-]); ``None``: the default."""

    time: float | None = None
    cable: str | None = None
    size: float | None = None


@dataclass(frozen=True)
class ScenarioConfig:
    """The ``scenarios:`` section: per-scenario settings (``None``: the defaults)."""

    convergence_offset: Mapping[str, float] | None = None
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    faults: Mapping[str, FaultConfig] = field(default_factory=dict)


# --------------------------------------------------------------------------------------
def parse_task(rd: Reader, raw: Any, base: Path, joints: Sequence[str] = ()) -> TaskConfig:
    m = rd.mapping(raw, "task", ("type",), ("file", "period", "amplitude", *FILE_MOTION_KEYS,
                                            *ANY_MOTION_KEYS))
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
    return TaskConfig(type=kind, file=file, period=period, amplitude=amplitude, explicit=True,
                      motion=parse_motion(rd, m, kind, joints))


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
    """The ``controller:`` section: the keys every controller shares, and the keys the
    controllers declare (:data:`~mbcdr_pin.variants.CONTROLLERS`)."""
    declared = variants.CONTROLLERS.all_keys()
    keys = ("type", "switching", "law", "stretch_compensation", "objective", *declared)
    s = rd.mapping(raw, "controller", (), keys)
    choices = {"type": variants.CONTROLLERS.names(), "switching": SWITCHING, "law": LAWS}
    vals: dict[str, Any] = {k: rd.choice(s[k], f"controller.{k}", c)
                            for k, c in choices.items() if k in s}
    if "objective" in s:
        vals["objective"] = rd.choice(s["objective"], "controller.objective",
                                      variants.OBJECTIVES.names())
    if "stretch_compensation" in s:
        vals["stretch_compensation"] = rd.boolean(s["stretch_compensation"],
                                                  "controller.stretch_compensation")
    gains = {k: controller_value(rd, s[k], m, f"controller.{k}", k)
             for k in declared if k in s}
    return ControllerConfig(gains=gains, **vals)


def controller_value(rd: Reader, value: Any, m: int, key: str, name: str) -> np.ndarray:
    """The value of a controller's declared key ``name``: (m,) for a per-winch gain, a
    0-d array for a scalar setting."""
    decl = variants.CONTROLLERS.all_keys()[name]
    out = decl.parse(rd, value, key, m)
    return out if decl.type == "floats" else np.array(out)


def setting_value(rd: Reader, value: Any, key: str, name: str) -> np.ndarray:
    """One scalar setting of a controller (a 0-d array, like the gains)."""
    return controller_value(rd, value, 1, key, name)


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


#: Load cells: the largest noise, bias and reading step accepted [N].
LOAD_CELL_MAX_N: Final = 1e4


def parse_load_cell(rd: Reader, raw: Any, m: int,
                    key: str = "simulation.load_cell") -> LoadCellConfig:
    """One load cell per cable: noise [N], bias [N] (one number or one per cable),
    bandwidth [Hz] (``null``: none), resolution [N] (``null``: ideal), seed."""
    s = rd.mapping(raw, key, (), ("noise_std", "bias", "cutoff_hz", "resolution", "seed"))
    vals: dict[str, Any] = {}
    if "noise_std" in s:
        vals["noise_std"] = rd.number(s["noise_std"], f"{key}.noise_std", lo=0.0,
                                      hi=LOAD_CELL_MAX_N, unit="N")
    if "bias" in s:
        b = s["bias"]
        if isinstance(b, Sequence) and not isinstance(b, str):
            vals["bias"] = rd.vector(b, f"{key}.bias", m)
            if np.any(np.abs(vals["bias"]) > LOAD_CELL_MAX_N):
                raise rd.fail(f"must be within +-{LOAD_CELL_MAX_N:g} N", f"{key}.bias", b)
        else:
            vals["bias"] = rd.number(b, f"{key}.bias", lo=-LOAD_CELL_MAX_N,
                                     hi=LOAD_CELL_MAX_N, unit="N")
    for k, unit, hi in (("cutoff_hz", "Hz", CUTOFF_HZ_MAX), ("resolution", "N", LOAD_CELL_MAX_N)):
        if s.get(k) is not None:
            vals[k] = rd.positive(s[k], f"{key}.{k}", unit=unit, hi=hi)
    if "seed" in s:
        vals["seed"] = rd.integer(s["seed"], f"{key}.seed", lo=0, hi=2**63 - 1)
    return LoadCellConfig(**vals, given=tuple(s))


def parse_simulation(rd: Reader, raw: Any, m: int = 0) -> SimulationConfig:
    s = rd.mapping(raw, "simulation", (),
                   ("duration", "dt_control", "dt_plant", "integrator", "encoder",
                    "load_cell"))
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
    if "load_cell" in s:
        vals["load_cell"] = parse_load_cell(rd, s["load_cell"], m)
    return SimulationConfig(**vals)


def parse_fault(rd: Reader, raw: Any, kind: str, key: str,
                cables: Sequence[str] = ()) -> FaultConfig:
    """A fault's settings (``scenarios.<kind>``, or the command line's ``--fault-*`` with
    ``key`` ``--fault``), checked against the keys it declares
    (:data:`~mbcdr_pin.variants.FAULTS`)."""
    spec = variants.FAULTS.get(kind)
    cli = key == "--fault"

    def where(k: str) -> str:
        return f"--fault-{k}" if cli else f"{key}.{k}"

    f = rd.mapping(raw, key, (), spec.key_names) if not cli else dict(raw)
    for k in f:
        if k not in spec.key_names:
            raise ConfigError(f"does not apply to {kind} (it takes "
                              f"{', '.join(where(a) for a in spec.key_names) or 'none'})",
                              key=where(k), value=f[k])
    vals = {k: spec.key(k).parse(rd, v, where(k)) for k, v in f.items()}
    cable = vals.get("cable")
    if cable is not None and cables and cable not in cables:
        raise ConfigError(f"not a cable (cables: {', '.join(cables)})", key=where("cable"),
                          value=cable, file=None if cli else rd.file)
    return FaultConfig(time=vals.get("time"), cable=cable, size=vals.get("size"))


def parse_scenarios(rd: Reader, raw: Any, joints: Sequence[str],
                    cables: Sequence[str] = ()) -> ScenarioConfig:
    kinds = variants.FAULTS.names()
    s = rd.mapping(raw, "scenarios", (), ("convergence", "disturbance", *kinds))
    faults = {kind: parse_fault(rd, s[kind], kind, f"scenarios.{kind}", cables)
              for kind in kinds if kind in s}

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
    return ScenarioConfig(convergence_offset=offset, disturbance=dist, faults=faults)
