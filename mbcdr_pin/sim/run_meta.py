"""The record of a run: what sim hands to report and viz with the arrays (data only).

:class:`RunMeta` is frozen and typed. It is built once, when the loop ends
(:func:`~mbcdr_pin.sim.loop.simulate`), from the loop's own facts and the scenario's
(:func:`~mbcdr_pin.sim.scenarios.plan_scenario`), and is saved in the result file as
JSON with :data:`VERSION` (:meth:`RunMeta.to_dict`, :meth:`RunMeta.from_dict`).

Version history: 1, the untyped metadata of the first result files (the same keys,
without ``meta_version``); 2, this record. A version-1 file loads as version 2 (no key
changed its meaning).

Blocks that other layers describe (the task, the options, the controller, the
supervisor's record, the faults) stay JSON mappings here, so that this module imports
nothing of them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Final

__all__ = ["VERSION", "RunMeta"]

#: The record's version (the ``meta_version`` key of its JSON).
VERSION: Final = 2

#: A JSON object describing something (the task, the controller, the supervisor).
Block = Mapping[str, Any]


@dataclass(frozen=True)
class RunMeta:
    """What a run was and what happened in it, besides the arrays.

    Attributes:
        joint_names, joint_kinds: the driven joints (``revolute`` or ``prismatic``).
        cable_names: the cables.
        t_min, t_max: (m,) tension bounds [N].
        torque_max: (m,) winch torque limits [N m].
        anchors: (m, 3) cable anchors in the world [m].
        guide_cables: the cable of each guide of the routed cables, in the order of the
            ``guides`` field (docs/routing.md); None without routed cables.
        end_effector: the end-effector frame, or None.
        urdf, cables: the files the robot was loaded from.
        scenario: the scenario preset; run: the run's label (``mass+20%``).
        mass_factor: the plant's mass scale [-].
        period: the task's period [s].
        task, options, controller, encoder, load_cell: descriptions of each (JSON).
        dt_control, dt_plant [s], integrator, duration [s]: the loop's timing.
        x0: the initial state ``[theta, dtheta, q, dq]``.
        pulse: the disturbance pulse (joint, torque, start_s, end_s), or None.
        offset: the convergence start's joint offsets, or None.
        patient: the active patient (intent, strength, omega_rad_s, zeta, delay_s,
            deviation, robot_attached), or None.
        faults: the faults, each with ``injected_s`` (None: never injected).
        safety: the supervisor's record (settings, events, states), or None.
        controller_events: what the controller did (re-entries planned).
        controller_tick_us_median, supervisor_us_median [us], wall_time_s [s],
            realtime_factor [-]: measured on the wall clock.
        loop_split_us_median: the median wall time per tick of each part of the loop
            [us]: ``controller`` (alone), ``supervisor`` (its check while running, None
            without one), ``plant`` (the torque's hold, the sub-steps and the
            observation of the state), ``sensors`` (encoders and load cells) and
            ``recorder`` (the row, the divergence guard); None for a record older than
            the split.
        loop_us_per_plant_step: the loop's wall time over its plant steps [us] (the
            figure to hold beside a simulator's step).
        loop_us_per_plant_step_median: the median wall time of a whole tick over its
            plant steps [us]: the same cost without the ticks a shared machine
            preempted.
        convergence_tol_rad [rad], slack_tension_n [N]: the thresholds of the metrics.
        diverged, diverged_at_s [s], divergence: the divergence guard's verdict.
        extra: keys given by a caller that the record does not know (kept as they are).
    """

    joint_names: tuple[str, ...] = ()
    joint_kinds: tuple[str, ...] = ()
    cable_names: tuple[str, ...] = ()
    t_min: tuple[float, ...] | None = None
    t_max: tuple[float, ...] | None = None
    torque_max: tuple[float, ...] | None = None
    anchors: tuple[tuple[float, ...], ...] | None = None
    guide_cables: tuple[int, ...] | None = None
    end_effector: str | None = None
    urdf: str | None = None
    cables: str | None = None
    scenario: str | None = None
    run: str | None = None
    mass_factor: float | None = None
    period: float | None = None
    task: Block | None = None
    options: Block | None = None
    controller: Block | str | None = None
    encoder: Block | None = None
    load_cell: Block | None = None
    dt_control: float | None = None
    dt_plant: float | None = None
    integrator: str | None = None
    duration: float | None = None
    x0: tuple[float, ...] | None = None
    pulse: Block | None = None
    offset: Block | None = None
    patient: Block | None = None
    faults: tuple[Block, ...] = ()
    safety: Block | None = None
    controller_events: tuple[Block, ...] = ()
    controller_tick_us_median: float | None = None
    supervisor_us_median: float | None = None
    wall_time_s: float | None = None
    realtime_factor: float | None = None
    loop_split_us_median: Block | None = None
    loop_us_per_plant_step: float | None = None
    loop_us_per_plant_step_median: float | None = None
    convergence_tol_rad: float | None = None
    slack_tension_n: float | None = None
    diverged: bool = False
    diverged_at_s: float | None = None
    divergence: str | None = None
    extra: Block = field(default_factory=dict)

    # ----------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, raw: Mapping[str, Any] | RunMeta | None) -> RunMeta:
        """The record from its JSON form (any version up to :data:`VERSION`); keys it
        does not know go to ``extra``."""
        if isinstance(raw, RunMeta):
            return raw
        raw = dict(raw or {})
        version = raw.pop("meta_version", 1)
        if not isinstance(version, int) or version > VERSION:
            raise ValueError(f"a run record of version {version!r}, newer than this "
                             f"release reads ({VERSION})")
        known = {f.name for f in fields(cls)} - {"extra"}
        given = {k: _frozen(k, v) for k, v in raw.items() if k in known}
        extra = {**dict(raw.get("extra") or {}),
                 **{k: v for k, v in raw.items() if k not in known and k != "extra"}}
        return cls(**given, extra=extra)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (lists for tuples), with ``meta_version``; None fields are kept
        so that a reader sees every key."""
        out: dict[str, Any] = {"meta_version": VERSION}
        for f in fields(self):
            if f.name != "extra":
                out[f.name] = _json(getattr(self, f.name))
        out.update(_json(dict(self.extra)))
        return out

    def with_values(self, **changes: Any) -> RunMeta:
        """A copy with some fields changed (unknown names go to ``extra``)."""
        return RunMeta.from_dict({**self.to_dict(), **changes})

    # ----------------------------------------------------------------------------------
    @property
    def controller_name(self) -> str | None:
        """The controller's name (``smc-reentry``, ...), or None."""
        c = self.controller
        if isinstance(c, Mapping):
            name = c.get("name")
            return None if name is None else str(name)
        return None if c is None else str(c)

    @property
    def injected_faults(self) -> list[Block]:
        """The faults that were injected during the run."""
        return [f for f in self.faults if f.get("injected_s") is not None]

    # read-only mapping access, for scripts written against the untyped metadata of
    # version 1 (``meta["cable_names"]``)
    def __getitem__(self, key: str) -> Any:
        d = self.to_dict()
        if key not in d:
            raise KeyError(key)
        return d[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.to_dict().get(key, default)

    def keys(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __contains__(self, key: object) -> bool:
        return key in self.to_dict()


_TUPLES: Final = frozenset({"joint_names", "joint_kinds", "cable_names", "t_min", "t_max",
                            "torque_max", "x0", "faults", "controller_events",
                            "guide_cables"})


def _frozen(name: str, value: Any) -> Any:
    """A JSON value as the field holds it (tuples for the sequences)."""
    if value is None:
        return None if name not in ("faults", "controller_events") else ()
    if name == "anchors":
        return tuple(tuple(float(c) for c in row) for row in value)
    if name in ("joint_names", "joint_kinds", "cable_names"):
        return tuple(str(v) for v in value)
    if name in _TUPLES and isinstance(value, Sequence) and not isinstance(value, str):
        return tuple(value)
    if name in _TUPLES and hasattr(value, "tolist"):
        v = value.tolist()
        return tuple(v) if isinstance(v, list) else (v,)
    return value


def _json(value: Any) -> Any:
    """Tuples as lists, recursively (the JSON form)."""
    if isinstance(value, tuple):
        return [_json(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json(v) for v in value]
    return value
