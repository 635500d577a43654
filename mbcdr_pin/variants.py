"""The five registries of variants and what each variant declares.

==================  ===============================  ======================================
registry            built-in variants in             one file declares
==================  ===============================  ======================================
:data:`CONTROLLERS` ``mbcdr_pin/control/variants/``  :class:`ControllerSpec`: keys (gains,
                                                     settings), baseline, build
:data:`FAULTS`      ``mbcdr_pin/sim/fault_kinds/``   :class:`FaultSpec`: keys (time, cable,
                                                     size), where it is injected, the
                                                     monitors that should see it, its
                                                     scenario
:data:`SCENARIOS`   ``mbcdr_pin/sim/scenario_kinds/`` :class:`ScenarioSpec` (a fault's
                    and every fault file             scenario is declared beside the fault)
:data:`MONITORS`    ``mbcdr_pin/safety/monitors/``   :class:`MonitorSpec`: its rows of the
                                                     supervisor's matrix, its message, what
                                                     a trip says about the cable
:data:`OBJECTIVES`  ``mbcdr_pin/tension/objectives/`` :class:`ObjectiveSpec`: the centre c
                                                     of :math:`\\tfrac12\\|T - c\\|^2`
==================  ===============================  ======================================

Everything here is data and imports nothing heavy: the command line's ``--help`` and the
cable file's validation read it. A variant's ``build`` (or ``inject``, ``rows``, ...) is
called by the layer that runs it and imports what it needs itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .registry import Key, Registry, Variant

__all__ = ["CONTROLLERS", "FAULTS", "MONITORS", "OBJECTIVES", "SCENARIOS",
           "ControllerContext", "ControllerSpec", "FaultSpec", "FaultTargets", "MonitorBlock",
           "MonitorContext", "MonitorSpec", "ObjectiveSpec", "ScenarioSpec", "fault_keys"]


# --------------------------------------------------------------------------------------
# Controllers
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerContext:
    """What a controller's build receives.

    Attributes:
        robot: the controller's model (CableRobot).
        reference: the sampled reference it tracks.
        options: the merged RunOptions.
        tension_solver: the tension solver of the options' objective.
        smc_gains, pd_gains: the model's default gains (``control.gains.model_gains``).
        given: the options' values of the keys this controller declares.
    """

    robot: Any
    reference: Any
    options: Any
    tension_solver: Any
    smc_gains: Any
    pd_gains: Any
    given: Mapping[str, Any]


@dataclass(frozen=True)
class ControllerSpec(Variant):
    """A controller (``--controller NAME``, ``controller.type``).

    Attributes:
        baseline: the controller ``--compare`` runs beside it.
        build: ``build(ctx: ControllerContext) -> Controller``.
        order: its place in the lists (``--help``, the docs).
    """

    baseline: str = ""
    build: Callable[[ControllerContext], Any] | None = None
    order: float = 100.0


# --------------------------------------------------------------------------------------
# Faults
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FaultTargets:
    """What a fault can act on at its tick: the plant, the encoders, the load cells and
    the supervisor (None without one)."""

    plant: Any
    encoder: Any
    load_cell: Any
    supervisor: Any


#: Where a fault acts.
FAULT_TARGETS = ("plant", "encoder", "load_cell", "supervisor", "task")
#: Where a fault's default moment is searched (``sim.fault_presets``): at the peak of the
#: planned tension, of the planned winch rate, half way through the first cycle, at 0.
STRIKES = ("peak_tension", "peak_rate", "half_period", "start")


@dataclass(frozen=True)
class FaultSpec(Variant):
    """A fault: what breaks, when, in the simulated world.

    Attributes:
        target: where it acts (:data:`FAULT_TARGETS`; ``task``: no injection, the task is
            changed before the run).
        on_a_cable: it acts on one cable (winch, encoder, load cell), named by ``cable``.
        timed: it strikes at a time (``time``); ``False``: from the start.
        size: its size key (None: it has none).
        monitors: the supervisor's monitors that should see it first (any of them).
        inject: ``inject(fault, targets: FaultTargets) -> None``, at its tick.
        strike: where its default moment and cable are searched (:data:`STRIKES`).
        leg_worst_case: on the leg, its default is the leg's worst cable break.
        size_format: how its size reads in a label (``"{:g} rad"``).
    """

    target: str = "plant"
    on_a_cable: bool = True
    timed: bool = True
    size: Key | None = None
    monitors: tuple[str, ...] = ()
    inject: Callable[[Any, FaultTargets], None] | None = None
    strike: str = "peak_tension"
    leg_worst_case: bool = False
    size_format: str = "{:g}"
    order: float = 100.0

    def __post_init__(self) -> None:
        if self.target not in FAULT_TARGETS:
            raise ValueError(f"fault {self.name}: target must be one of {FAULT_TARGETS}")
        if self.strike not in STRIKES:
            raise ValueError(f"fault {self.name}: strike must be one of {STRIKES}")
        if self.target != "task" and self.inject is None:
            raise ValueError(f"fault {self.name}: an injected fault declares inject")
        object.__setattr__(self, "keys", fault_keys(self.timed, self.on_a_cable, self.size))


#: The time of a fault [s].
FAULT_TIME = Key("time", "float", unit="s", range=(0.0, 86400.0),
                 help="when it strikes", default_text="its preset")
#: The cable of a fault.
FAULT_CABLE_HELP = "the cable (winch, encoder, load cell) it strikes"


def fault_keys(timed: bool, on_a_cable: bool, size: Key | None) -> tuple[Key, ...]:
    """The keys of a fault (``scenarios.<fault>`` and ``--fault-*``): time, cable, size.
    The cable is a name of the model's cables (checked against the model)."""
    out = []
    if timed:
        out.append(FAULT_TIME)
    if on_a_cable:
        out.append(Key("cable", "name", help=FAULT_CABLE_HELP,
                       default_text="its preset"))
    if size is not None:
        out.append(size)
    return tuple(out)


# --------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ScenarioSpec(Variant):
    """A scenario preset (``--scenario NAME``): the fields of ``sim.scenarios.Scenario``.

    Attributes:
        cycles, duration, offset_start, mass_factors, pulse, encoder, load_cell, fault,
        passive_known, patient, cables: as ``sim.scenario_presets.Scenario``.
        checks: the keyword arguments of its ``Checks`` (what its runs must satisfy).
        order: its place in the lists.
    """

    cycles: float = 3.0
    duration: float | None = None
    offset_start: bool = False
    mass_factors: tuple[float, ...] = (1.0,)
    pulse: bool = False
    encoder: Mapping[str, Any] = field(default_factory=dict)
    load_cell: Mapping[str, Any] = field(default_factory=dict)
    fault: str | None = None
    checks: Mapping[str, Any] = field(default_factory=dict)
    passive_known: bool = True
    patient: bool = False
    cables: bool = True
    order: float = 100.0


# --------------------------------------------------------------------------------------
# Supervisor monitors
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MonitorContext:
    """What a monitor's rows are built from.

    Attributes:
        robot: the controller's model; settings: the SafetySettings; dt: the control
        period [s]; n, m, p: joints, cables, m - n.
    """

    robot: Any
    settings: Any
    dt: float
    n: int
    m: int
    p: int


@dataclass(frozen=True)
class MonitorBlock:
    """Rows :math:`y = C z + c \\ge 0` on the supervisor's reading vector z.

    Attributes:
        coef: z's block name -> a vector (a diagonal on that block, one row per entry) or
            a matrix (rows x block size).
        const: the constant c (one per row).
        channels: what each row watches (a cable, a joint, a direction).
    """

    coef: Mapping[str, Any]
    const: Any
    channels: tuple[str, ...]


#: What a trip of a monitor says about its channel's cable (``safety.supervisor``).
VERDICTS = ("", "unusable", "bad_encoder", "bad_cell", "frozen_or_runaway")


@dataclass(frozen=True)
class MonitorSpec(Variant):
    """A supervisor monitor: linear inequalities on one tick's readings.

    Attributes:
        rows: ``rows(ctx: MonitorContext) -> list[MonitorBlock]`` (no rows: it is not
            built for this model, for example the residual of a square robot).
        detail: ``detail(z: dict of z's blocks (and ``e``, the filtered state, and
            ``dt``, the control period), ch: int, settings) -> str``, the event's
            message when it trips on channel ``ch``: it prints the quantity its rows
            compare with their limit, with its unit, and the limit.
        state: ``state(ctx) -> coef``: the monitor's filtered state (z's ``elc`` block,
            carried to the next tick), or None; at most one monitor keeps it.
        names_cable: a trip names the cable at fault (left out of the reaction).
        blames: when a trip names no cable, this monitor's worst row blames one.
        verdict: what a trip says about that cable (:data:`VERDICTS`).
        hold: how long a row must stay violated before it trips [s], when the safety
            settings name no hold for this monitor (one tick at least).
        order: its rows' place in the matrix (the first row past its hold trips).
    """

    rows: Callable[[MonitorContext], list[MonitorBlock]] | None = None
    detail: Callable[..., str] | None = None
    state: Callable[[MonitorContext], Mapping[str, Any]] | None = None
    names_cable: bool = False
    blames: bool = False
    verdict: str = ""
    hold: float = 0.0
    order: float = 100.0

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"monitor {self.name}: verdict must be one of {VERDICTS}")


# --------------------------------------------------------------------------------------
# Tension objectives
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ObjectiveSpec(Variant):
    r"""A tension objective, :math:`\min \tfrac12\|T - c\|^2` subject to the bounds.

    Attributes:
        centre: ``centre(t_min, t_max) -> c`` (arrays of m) [N].
        order: its place in the lists.
    """

    centre: Callable[[Any, Any], Any] | None = None
    order: float = 100.0


CONTROLLERS: Registry[ControllerSpec] = Registry(
    "controller", "--controller", ("mbcdr_pin.control.variants",), default="smc-reentry")
FAULTS: Registry[FaultSpec] = Registry("fault", "fault", ("mbcdr_pin.sim.fault_kinds",))
SCENARIOS: Registry[ScenarioSpec] = Registry(
    "scenario", "--scenario", ("mbcdr_pin.sim.scenario_kinds", "mbcdr_pin.sim.fault_kinds"),
    default="nominal")
MONITORS: Registry[MonitorSpec] = Registry("monitor", "monitor",
                                           ("mbcdr_pin.safety.monitors",))
OBJECTIVES: Registry[ObjectiveSpec] = Registry(
    "objective", "controller.objective", ("mbcdr_pin.tension.objectives",),
    default="mid_range")
