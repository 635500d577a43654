"""The options of a run, merged in one place: command line > YAML > preset > defaults.

:func:`merge_options` is the only place where the four sources meet. Each field of
:class:`RunOptions` takes the first value set, in that order. Every value arrives
validated: the YAML by :mod:`mbcdr_pin.config.sections`, the command line and Python
overrides here, by the same validators.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import variants
from ..config import sections, validators
from ..config.validators import Reader
from ..exceptions import ConfigError
from .scenario_presets import Scenario, resolve_scenario

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["EncoderOptions", "LoadCellOptions", "RunOptions", "merge_options"]


@dataclass(frozen=True)
class EncoderOptions:
    """Encoder settings: counts per revolution (None: ideal), noise [rad], rate-filter
    cutoff [Hz] (None: raw difference), seed."""

    resolution: int | None = None
    noise_std: float = 0.0
    cutoff_hz: float | None = 250.0
    seed: int = 0

    def as_kwargs(self) -> dict[str, Any]:
        return {"resolution": self.resolution, "noise_std": self.noise_std,
                "cutoff_hz": self.cutoff_hz, "seed": self.seed}


@dataclass(frozen=True)
class LoadCellOptions:
    """Load-cell settings (:class:`~mbcdr_pin.sim.sensors.LoadCell`): noise [N], bias [N]
    (one number or one per cable), bandwidth [Hz] (None: none), resolution [N] (None:
    ideal), seed. The defaults are ideal cells."""

    noise_std: float = 0.0
    bias: float | np.ndarray = 0.0
    cutoff_hz: float | None = None
    resolution: float | None = None
    seed: int = 0

    def as_kwargs(self) -> dict[str, Any]:
        return {"noise_std": self.noise_std,
                "bias": np.asarray(self.bias).tolist(),
                "cutoff_hz": self.cutoff_hz, "resolution": self.resolution, "seed": self.seed}


@dataclass(frozen=True)
class FaultOptions:
    """A fault scenario's overrides from the command line: time [s], cable (name), size
    (glitch [rad], bias [N], overspeed factor [-]); None: the cable file's or the
    default (:mod:`mbcdr_pin.sim.fault_presets`)."""

    time: float | None = None
    cable: str | None = None
    size: float | None = None

    def as_kwargs(self) -> dict[str, Any]:
        return {"time": self.time, "cable": self.cable, "size": self.size}


@dataclass(frozen=True)
class RunOptions:
    """Everything that decides a run, once merged (:func:`merge_options`).

    Attributes:
        scenario: the preset's name.
        controller: a declared controller (:data:`~mbcdr_pin.variants.CONTROLLERS`).
        compare: also run the controller's baseline (its declaration's ``baseline``).
        duration: simulated time [s]; ``None``: the preset's (cycles of the task).
        dt_control, dt_plant: controller period and plant step [s].
        integrator: ``verlet``, ``rk4`` or ``euler``.
        switching, law, stretch_compensation, objective: the controller's settings.
        gains: the controllers' declared keys by name (``lambda``, ``K``, ..., each an (m,)
            array for a per-winch gain, a 0-d array for a scalar setting); the others come
            from the model's rule (:func:`~mbcdr_pin.control.gains.model_gains`).
        encoder: the encoder settings.
        load_cell: the load-cell settings.
        safety: run the supervisor (:mod:`mbcdr_pin.safety`); the cable file's
            ``safety.enabled`` can also turn it off.
        fault: a fault scenario's overrides.
        force: run even when the pre-run check finds the reference infeasible.
        progress: a progress bar on stderr.
        sources: where each non-default field came from (``cli``, ``yaml``, ``preset``).
    """

    scenario: str = "nominal"
    controller: str = "smc-reentry"
    compare: bool = False
    duration: float | None = None
    dt_control: float = 1e-3
    dt_plant: float = 5e-4
    integrator: str = "verlet"
    switching: str = "sat"
    law: str = "corrected"
    stretch_compensation: bool = True
    objective: str = "mid_range"
    gains: Mapping[str, np.ndarray] = field(default_factory=dict)
    encoder: EncoderOptions = field(default_factory=EncoderOptions)
    load_cell: LoadCellOptions = field(default_factory=LoadCellOptions)
    safety: bool = True
    fault: FaultOptions = field(default_factory=FaultOptions)
    force: bool = False
    progress: bool = False
    sources: Mapping[str, str] = field(default_factory=dict)

    def gains_for(self, controller: str) -> dict[str, np.ndarray]:
        """The gain overrides that belong to ``controller``."""
        return {k: v for k, v in self.gains.items() if k in sections.GAINS[controller]}

    def describe(self) -> dict[str, Any]:
        """JSON-ready, for the provenance of the summary."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "gains":
                v = {k: np.asarray(g).tolist() for k, g in v.items()}
            elif f.name in ("encoder", "load_cell", "fault"):
                v = v.as_kwargs()
            elif f.name == "sources":
                v = dict(v)
            out[f.name] = v
        return out


#: Command-line keys (``mbcdr run`` options) that set a field directly.
_CLI_FIELDS = ("scenario", "controller", "compare", "duration", "switching", "objective",
               "force", "progress", "dt_control", "dt_plant", "integrator", "law",
               "stretch_compensation", "safety")


def merge_options(robot: CableRobot, scenario: Scenario | str = "nominal",
                  cli: Mapping[str, Any] | None = None) -> RunOptions:
    """Merge the run options: command line > YAML > preset > defaults.

    Args:
        robot: its cable file's ``controller:`` and ``simulation:`` sections are the YAML
            layer.
        scenario: the preset (a :class:`~mbcdr_pin.sim.scenarios.Scenario` or its name).
        cli: overrides from the command line or from Python, by :class:`RunOptions` field
            name, plus ``gains`` (YAML keys to a number or a list of m numbers) and
            ``encoder`` (a mapping of :class:`EncoderOptions` fields). ``None`` values
            are ignored (not set).

    Raises:
        ConfigError: an unknown or bad value (naming ``--key``), or gains on the command
            line that the chosen controller does not use (without ``compare``).
    """
    sc = resolve_scenario(scenario)
    cli = {k: v for k, v in (cli or {}).items() if v is not None}
    unknown = sorted(set(cli) - set(_CLI_FIELDS) - {"gains", "encoder", "fault"})
    if unknown:
        allowed = ", ".join(sorted({*_CLI_FIELDS, "gains", "encoder", "fault"}))
        raise ConfigError(f"unknown run option '{unknown[0]}' (allowed: {allowed})",
                          key=unknown[0])
    rd = Reader(None)
    cfg = robot.config
    yc, ys = cfg.controller, cfg.simulation
    values: dict[str, Any] = {"scenario": sc.name}
    sources: dict[str, str] = {}

    def pick(name: str, yaml_value: Any, preset_value: Any = None) -> None:
        for src, v in (("cli", cli.get(name)), ("yaml", yaml_value), ("preset", preset_value)):
            if v is not None:
                values[name] = v
                sources[name] = src
                return

    pick("controller", yc.type)
    pick("switching", yc.switching)
    pick("law", yc.law)
    pick("stretch_compensation", yc.stretch_compensation)
    pick("objective", yc.objective)
    pick("duration", ys.duration, sc.duration)
    pick("dt_control", ys.dt_control)
    pick("dt_plant", ys.dt_plant)
    pick("integrator", ys.integrator)
    for flag in ("compare", "force", "progress", "safety"):
        if flag in cli:
            values[flag] = validators.boolean(cli[flag], f"--{flag}")
    # validate what came from the command line / Python (the YAML is validated already)
    checks = {"controller": sections.CONTROLLERS, "switching": sections.SWITCHING,
              "law": sections.LAWS, "objective": sections.OBJECTIVES,
              "integrator": sections.INTEGRATORS}
    for name, choices in checks.items():
        if sources.get(name) == "cli":
            rd.choice(values[name], f"--{name}", choices)
    if sources.get("duration") == "cli":
        values["duration"] = rd.positive(values["duration"], "--duration", unit="s",
                                         hi=sections.DURATION_MAX)
    for name, (lo, hi) in (("dt_control", sections.DT_CONTROL_RANGE),
                           ("dt_plant", sections.DT_PLANT_RANGE)):
        if sources.get(name) == "cli":
            values[name] = rd.number(values[name], f"--{name}", lo=lo, hi=hi, unit="s")
    if sources.get("stretch_compensation") == "cli":
        rd.boolean(values["stretch_compensation"], "--stretch-compensation")

    # gains: YAML first, then the command line over it; a gain of the controller that does
    # not run is refused (it would be silently ignored), unless both run (compare)
    m = robot.n_cables
    chosen = values.get("controller", RunOptions.controller)
    used = set(sections.GAINS[chosen])
    if values.get("compare", False):
        used |= set(sections.GAINS[sections.BASELINE[chosen]])
    baseline = sections.BASELINE[chosen]

    def hint(k: str, setting: str) -> str:
        """What would make the key count: --compare only when the baseline takes it."""
        if k in sections.GAINS[baseline] and not values.get("compare", False):
            return f"{setting}, or add --compare to run its baseline {baseline} too"
        return setting

    gains: dict[str, np.ndarray] = dict(yc.gains)
    for k in gains:
        if k not in used:
            users = [c for c, table in sections.GAINS.items() if k in table]
            raise ConfigError(f"is a setting of {' and '.join(users)}; this run uses "
                              f"{chosen} ({hint(k, 'set controller.type')})",
                              file=cfg.file, key=f"controller.{k}",
                              value=np.asarray(gains[k]).tolist())
    cli_gains = cli.get("gains") or {}
    if not isinstance(cli_gains, Mapping):
        raise ConfigError("expected a mapping of gains", key="gains", value=cli_gains)
    for k, v in cli_gains.items():
        users = [c for c, table in sections.GAINS.items() if k in table]
        if not users:
            known = "; ".join(f"{c.name}: {', '.join(c.key_names)}"
                              for c in variants.CONTROLLERS if c.keys)
            raise ConfigError(f"unknown gain (gains: {known})", key=f"--{k}", value=v)
        if k not in used:
            raise ConfigError(f"is a gain of {' and '.join(users)}, not of the chosen "
                              f"{chosen} ({hint(k, 'choose one with --controller')})",
                              key=f"--{k}", value=v)
        gains[k] = sections.controller_value(rd, v, m, f"--{k}", k)
        sources[f"gains.{k}"] = "cli"
    values["gains"] = gains

    # encoder: defaults < preset < YAML < command line, key by key
    enc: dict[str, Any] = EncoderOptions().as_kwargs()
    enc.update(sc.encoder)
    ye = ys.encoder
    for k in ye.given:
        enc[k] = getattr(ye, k)
    cli_enc = cli.get("encoder") or {}
    if cli_enc:
        parsed = sections.parse_encoder(rd, dict(cli_enc), key="--encoder")
        for k in parsed.given:
            enc[k] = getattr(parsed, k)
    values["encoder"] = EncoderOptions(**enc)
    # load cells: defaults < preset < YAML, key by key
    cells: dict[str, Any] = LoadCellOptions().as_kwargs()
    cells.update(sc.load_cell)
    yl = ys.load_cell
    for k in yl.given:
        cells[k] = getattr(yl, k)
    values["load_cell"] = LoadCellOptions(**cells)
    values["fault"] = _fault_options(rd, robot, sc, cli.get("fault") or {})
    values["sources"] = sources
    return RunOptions(**values)


def _fault_options(rd: Reader, robot: CableRobot, sc: Scenario,
                   given: Mapping[str, Any]) -> FaultOptions:
    """The command line's fault overrides, validated; refused off a fault scenario."""
    given = {k: v for k, v in given.items() if v is not None}
    if not given:
        return FaultOptions()
    unknown = sorted(set(given) - {"time", "cable", "size"})
    if unknown:
        raise ConfigError(f"unknown fault option '{unknown[0]}'", key=unknown[0])
    if sc.fault is None:
        key = f"--fault-{sorted(given)[0]}"
        raise ConfigError("applies to a fault scenario only "
                          f"({', '.join(variants.FAULTS.names())})", key=key,
                          value=given[sorted(given)[0]])
    f = sections.parse_fault(rd, given, sc.fault, "--fault", robot.cable_names)
    return FaultOptions(time=f.time, cable=f.cable, size=f.size)


def with_options(options: RunOptions, **changes: Any) -> RunOptions:
    """A copy with some fields changed (``dataclasses.replace``)."""
    return replace(options, **changes)
