r"""The supervisor's diagnosis: which fault class explains a trip, and on which cable.

A monitor trips on a symptom (a reading moved too far, a residual, a speed); the symptom
alone does not say what failed: a winch whose motor is lost pays out its cable and its
reading jumps, as an encoder that loses counts does. At the trip the supervisor tests the
readings of the tick against the signature of each fault class, in this order (the
first that holds names the class, and the cable that shows it):

=================  ====================================================================
class              signature in one tick's readings (channel j)
=================  ====================================================================
e-stop             the emergency-stop input
overrun            a tick overran its deadline (``overrun_action: stop``)
motor-loss         over the last interval the drive applied almost none of the torque
                   it was commanded, :math:`|\tau_{a,j}| <` :data:`MOTOR_OFF`
                   :math:`|\tau_{c,j}|`, a command of at least :data:`MOTOR_CMD` ×
                   torque_max (the drive's own current reading): the motor gives none
cable-break        the load cell reads below the tension band's floor, :math:`T_j <
                   t_{min,j} - \delta`, while its drive applies its torque: the cable
                   carries nothing
encoder-freeze     the reading did not change over the tick, :math:`q_j = q_{j}^-`,
                   while the commanded motion over the tick is two counts or more
encoder-glitch     the reading moved farther than the encoder-jump limit beyond the
                   commanded motion, :math:`|q_j - q_j^- - \dot q_{d,j}\Delta t| >`
                   ``encoder_jump``, with its drive and its cell consistent
load-cell-bias     (a trip of the residual or the winch-model monitor) the load cell
                   disagrees with its winch's own equation (eq. 10, filtered) by at
                   least half the winch-model band, the most of all cells
overspeed          (a trip of a speed monitor) none of the above: the motion itself is
                   too fast
range-of-motion    (a trip of ``rom``) none of the above
torque-saturation  (a trip of ``torque``) none of the above
unexplained        nothing above holds: the readings disagree, no single channel shows why
=================  ====================================================================

The order goes from the most direct evidence (a drive's own current, a cell that reads
nothing) to the least; a lost motor also drops its cable's tension and makes its reading
jump, a broken cable makes its winch's reading race, so those signatures come first.

Each class names what the reaction does with the channel it blames (:data:`DIAGNOSES`):
the cable of a lost motor or a broken cable is left out (it cannot pull); a winch
whose encoder failed pulls in torque mode, without it; a winch whose cell is biased
feeds its planned tension forward instead of the reading.

The class names are those of the faults (:data:`~mbcdr_pin.variants.FAULTS`) they
explain, so that a fault run's diagnosis is checked against the injected kind.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

import numpy as np

if TYPE_CHECKING:
    from .settings import SafetySettings

__all__ = ["DIAGNOSES", "MOTOR_CMD", "MOTOR_OFF", "Diagnosis", "diagnose"]

#: Every class the supervisor can name, with what it says about the channel it blames
#: (the verdicts of :data:`~mbcdr_pin.variants.VERDICTS`; "" blames none).
DIAGNOSES: Final = {
    "e-stop": "", "overrun": "", "motor-loss": "unusable", "cable-break": "unusable",
    "encoder-freeze": "bad_encoder", "encoder-glitch": "bad_encoder",
    "load-cell-bias": "bad_cell", "overspeed": "", "range-of-motion": "",
    "torque-saturation": "", "unexplained": "",
}
#: A drive applies "no torque" below this fraction of its command [-].
MOTOR_OFF: Final = 0.05
#: ... when the command is at least this fraction of its torque_max [-].
MOTOR_CMD: Final = 0.002
#: The trips that compare sensors with each other (the load-cell class needs one).
_SENSOR_MONITORS: Final = ("residual", "winch_model")
#: The class of a trip that no channel explains, by its monitor.
_BY_MONITOR: Final = {"joint_speed": "overspeed", "winch_speed": "overspeed",
                      "rom": "range-of-motion", "torque": "torque-saturation",
                      "e_stop": "e-stop", "overrun": "overrun"}


@dataclass(frozen=True)
class Diagnosis:
    """The fault class a trip is blamed on (module docs).

    Attributes:
        kind: the class (a key of :data:`DIAGNOSES`).
        cable: the index of the cable it blames, or None.
        detail: why, with the quantities compared and their units.
    """

    kind: str
    cable: int | None
    detail: str

    @property
    def verdict(self) -> str:
        """What the reaction does with the blamed channel (:data:`DIAGNOSES`)."""
        return DIAGNOSES[self.kind] if self.cable is not None else ""

    def describe(self, names: Sequence[str]) -> dict[str, Any]:
        return {"kind": self.kind,
                "cable": None if self.cable is None else names[self.cable],
                "detail": self.detail}


def diagnose(monitor: str, z: Mapping[str, np.ndarray], e: np.ndarray,
             settings: SafetySettings, names: Sequence[str], torque_max: np.ndarray,
             dt: float, *, encoder_step: float = 0.0) -> Diagnosis:
    """The class of a trip of ``monitor`` from the tick's readings (module docs).

    Args:
        monitor: the monitor that tripped (``e_stop`` and ``overrun`` for the inputs).
        z: the tick's reading blocks by name (the supervisor's ``T``, ``q``, ``q_prev``,
            ``dq_d``, ``tau_prev`` (the torque the drives applied over the last interval)
            and ``cmd_prev`` (the torque commanded for it)).
        e: the winch model's filtered disagreement per cable [N].
        settings: the thresholds.
        names: the cables' names.
        torque_max: (m,) the motors' limits [N m].
        dt: the control period [s].
        encoder_step: one count [rad] (0: an ideal encoder).
    """
    if monitor in ("e_stop", "overrun"):
        return Diagnosis(_BY_MONITOR[monitor], None,
                         "the emergency stop was pressed" if monitor == "e_stop" else
                         "a controller tick overran its deadline")
    T, q, q_prev = z["T"], z["q"], z["q_prev"]
    cmd, applied, dq_d = z["cmd_prev"], z["tau_prev"], z["dq_d"]
    tmax = np.asarray(torque_max, float)
    # a drive that applies (almost) nothing of a clear command: the motor gives no torque
    off = (np.abs(cmd) >= MOTOR_CMD * tmax) & (np.abs(applied) < MOTOR_OFF * np.abs(cmd))
    if off.any():
        j = int(np.argmax(np.where(off, np.abs(cmd), -np.inf)))
        return Diagnosis("motor-loss", j,
                         f"motor loss of {names[j]}: its drive applied {applied[j]:+.3f} N m "
                         f"of the {cmd[j]:+.3f} N m commanded")
    low = T < settings.t_low
    if low.any():
        j = int(np.argmax(np.where(low, settings.t_low - T, -np.inf)))
        return Diagnosis("cable-break", j,
                         f"cable break of {names[j]}: its load cell reads {T[j]:.1f} N, "
                         f"below {settings.t_low[j]:.1f} N, while its drive applies "
                         f"{applied[j]:+.3f} N m")
    moved = q - q_prev
    planned = dq_d * dt
    frozen = (moved == 0.0) & (np.abs(planned) >= max(2.0 * encoder_step, 1e-6))
    if frozen.any():
        j = int(np.argmax(np.where(frozen, np.abs(planned), -np.inf)))
        return Diagnosis("encoder-freeze", j,
                         f"encoder freeze of {names[j]}: its reading did not change over the "
                         f"tick while its winch was commanded to move {planned[j]:+.4g} rad")
    jump = moved - planned
    lim = np.asarray(settings.encoder_jump, float)
    over = np.abs(jump) > lim
    if over.any():
        j = int(np.argmax(np.where(over, np.abs(jump) / lim, -np.inf)))
        return Diagnosis("encoder-glitch", j,
                         f"encoder glitch of {names[j]}: its reading moved {moved[j]:+.4g} rad "
                         f"in one tick, {jump[j]:+.4g} rad beyond the commanded "
                         f"{planned[j]:+.4g} rad (limit {lim[j]:.4g} rad), its drive and "
                         "load cell consistent")
    band = float(settings.winch_model)
    if monitor in _SENSOR_MONITORS and e.size:
        j = int(np.argmax(np.abs(e)))
        if abs(float(e[j])) >= 0.5 * band:
            return Diagnosis("load-cell-bias", j,
                             f"load-cell bias of {names[j]}: its cell reads {-e[j]:+.1f} N "
                             f"off its winch's model (band {band:g} N), its encoder and "
                             "drive consistent")
    kind = _BY_MONITOR.get(monitor, "unexplained")
    what = {"overspeed": "the motion is faster than its limit",
            "range-of-motion": "the limb left its range of motion",
            "torque-saturation": "a motor torque is saturated",
            "unexplained": "the sensors disagree and no single channel shows why"}[kind]
    return Diagnosis(kind, None, f"{kind}: {what}, with every drive, cable and encoder "
                                 "consistent")
