"""What a scenario requires of its runs (data only): read by the scenarios, which
declare it, and by the metrics, which decide it from a Result."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Checks"]


@dataclass(frozen=True)
class Checks:
    """What a scenario requires of its runs (the exit-status rules of ``mbcdr run``).

    Attributes:
        converge: the winch error must end below the convergence tolerance.
        transient_slack: slack is allowed before convergence (a run that starts off its
            reference, or is pushed off it); never after it.
        fault: a fault scenario: the supervisor must trip within ``detect_within`` [s]
            of the fault, the limb be at rest within ``rest_within`` [s] of it, no joint
            beyond its range of motion and no tension above t_max after it. Any other
            scenario fails on a protective stop.
        cables: the robot's cables are on the limb (False: the limb alone, whose slack
            cables are not a failure).
    """

    converge: bool = True
    transient_slack: bool = False
    fault: bool = False
    detect_within: float = 0.01
    rest_within: float = 1.0
    cables: bool = True
