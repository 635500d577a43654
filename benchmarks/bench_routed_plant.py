"""The plant step with routed cables against the same robot with straight ones.

Prints one JSON object: for each routed model (``tests/models/leg5_routed.yaml``, whose
hamstring cable runs over a guide on the thigh; ``tests/models/arm2_routed.yaml``, whose
forearm cable runs over two guides on the upper arm) and the same cable file with its
``route:`` keys dropped (each cable straight from its winch to its attachment), the
median time of one plant step
(velocity Verlet, the kernel ``Plant`` picks, with ``advance(2)``, a control tick's two
steps, halved) for the straight and the routed model [us], and their ratio
``routed_over_straight`` (target <= 1.5, docs/routing.md); the same with the reference
kernel. The plant starts at rest at home, pretensioned (:func:`~mbcdr_pin.sim.plant.
static_pretension`), the motors at the pretension's torques.

Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import dumps, median_us, take_markdown_option  # noqa: E402

from mbcdr_pin import CableRobot  # noqa: E402
from mbcdr_pin.config import load_yaml, parse_config  # noqa: E402
from mbcdr_pin.sim.plant import Plant, static_pretension  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "tests" / "models"
ROUTED = {"leg": MODELS / "leg5_routed.yaml", "arm": MODELS / "arm2_routed.yaml"}
TARGET = 1.5


def _robot(path: Path, straight: bool) -> CableRobot:
    """The model of ``path``; with ``straight``, its cables without their routes."""
    raw = load_yaml(path)
    if straight:
        for cab in raw["cables"]:
            cab.pop("route", None)
    return CableRobot.from_config(parse_config(raw, path))


def _step_us(robot: CableRobot, kernel: str) -> tuple[float, str]:
    q0, T0, _ = static_pretension(robot, robot.home)
    p = Plant(robot, kernel=kernel)
    tau = -p.r * T0
    p.reset(p.pack(robot.home, None, q0), tau=tau)

    def tick() -> None:
        p.set_torque(tau)
        p.advance(2, observe=True)
        p.observe()

    us = median_us(tick, number=2000, repeat=7) / 2.0
    if not np.all(np.isfinite(p.x)):
        raise RuntimeError("the plant diverged while timed")
    return us, p.kernel


def main() -> dict:
    out: dict = {"target_ratio": TARGET, "pairs": {}}
    for name, path in ROUTED.items():
        row: dict = {"model": path.name}
        straight, routed = _robot(path, True), _robot(path, False)
        for kernel in ("auto", "reference"):
            s_us, s_kernel = _step_us(straight, kernel)
            r_us, r_kernel = _step_us(routed, kernel)
            key = "step_us" if kernel == "auto" else "step_us_reference_kernel"
            row[key] = {"straight": s_us, "routed": r_us, "routed_over_straight": r_us / s_us,
                        "kernel": r_kernel if r_kernel == s_kernel else
                        f"{s_kernel} / {r_kernel}"}
        row["within_target"] = row["step_us"]["routed_over_straight"] <= TARGET
        out["pairs"][name] = row
    return out


if __name__ == "__main__":
    take_markdown_option()
    print(dumps(main(), indent=2))
