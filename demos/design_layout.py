"""Design the default cable layout: the largest worst-case tension margin over the gait.

Runs :func:`mbcdr_pin.layout.design_layout` on the default leg and the default gait
cycle, prints the layout and its figures, and with ``--write`` rewrites ``cables.yaml``
(winch, bounds and cable parameters are kept from the current file). Then it checks the
written layout with the exact tensionability check (``mbcdr check``).

    python demos/design_layout.py [--samples 1500] [--seed 0] [--write]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from mbcdr_pin import CableRobot
from mbcdr_pin.check import check_reference
from mbcdr_pin.config import load_yaml
from mbcdr_pin.layout import design_layout
from mbcdr_pin.patient import make_patient_urdf
from mbcdr_pin.resources import default_cables
from mbcdr_pin.trajectory import build_reference, default_trajectory

ROOT = Path(__file__).resolve().parents[1]


def layout_yaml(template: dict, result, stats: str) -> str:
    """cables.yaml text: the template's robot, joints, winch, bounds and cable keys."""
    first = template["cables"][0]
    cables = []
    for site, anchor, attach in zip(result.sites, result.anchors, result.attachments):
        cables.append({
            "name": site.name,
            "anchor": {"relative_to": "hip",
                       "point": [round(float(v), 4) for v in anchor]},
            "attachment": attach,
            "winch": first["winch"], "bounds": first["bounds"], "cable": first["cable"],
        })
    body = {"robot": template["robot"], "gravity": template.get("gravity", [0, 0, -9.81]),
            "joints": template["joints"], "cables": cables}
    for key in ("controller", "simulation"):
        if key in template:
            body[key] = template[key]
    head = ("# Default cable layout for urdf/lower_limb.urdf, found by demos/design_layout.py\n"
            "# (the largest worst-case tension margin over the default gait cycle).\n"
            "# Anchors are relative to the hip joint centre (world axes: x forward, z up),\n"
            "# attachments are fractions along the thigh and shank (front or back surface)\n"
            "# and the heel and toe frames of the foot, so the layout scales with the patient.\n"
            + "".join(f"# {line}\n" for line in stats.splitlines()))
    return head + yaml.dump(body, Dumper=_Dumper, sort_keys=False, default_flow_style=None,
                            width=100)


class _Dumper(yaml.SafeDumper):
    """Writes every cable in full (no YAML aliases)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1500, help="random candidates per pattern")
    ap.add_argument("--refine", type=int, default=3, help="candidates refined by Nelder-Mead")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--points", type=int, default=100, help="gait samples per cycle")
    ap.add_argument("--write", action="store_true", help="rewrite cables.yaml")
    ap.add_argument("--patients", default="1.50:45:female,1.50:110:male,1.95:45:female,"
                    "1.95:110:male", help="other patients the layout must serve, as "
                    "height:mass:sex,... ('' for the default patient only)")
    args = ap.parse_args()

    path = default_cables()
    robot = CableRobot.from_files(None, path)
    traj = default_trajectory(robot)
    t = np.linspace(0.0, traj.period, args.points, endpoint=False)
    ref = build_reference(robot, traj, t)
    patients = []
    tmp = Path(tempfile.mkdtemp(prefix="mbcdr-layout-"))
    for spec in filter(None, args.patients.split(",")):
        h, mass, sex = spec.split(":")
        urdf = tmp / f"patient_{h}_{mass}_{sex}.urdf"
        make_patient_urdf(float(h), float(mass), sex, path=urdf)
        pr = CableRobot.from_files(urdf, path)
        ptraj = default_trajectory(pr)
        patients.append((pr, build_reference(pr, ptraj, t)))
    t0 = time.perf_counter()
    res = design_layout(robot, ref, patients=patients, samples=args.samples,
                        refine=args.refine, seed=args.seed, progress=True)
    wall = time.perf_counter() - t0
    stats = (f"search: seed {args.seed}, {args.samples} candidates x pattern, "
             f"{res.evaluations} evaluations, {wall:.0f} s; patients: default 1.75:75:male"
             f"{',' if args.patients else ''}{args.patients};\n"
             f"worst-case margin {res.worst_margin:.2f} N, mean margin {res.mean_margin:.2f} N "
             f"over {args.points} samples of the gait cycle, worst patient; "
             f"interference: {res.interference}")
    print(stats)
    for s, a, att in zip(res.sites, res.anchors, res.attachments):
        print(f"  {s.name:<12s} anchor (hip +) {np.round(a, 3)}  attachment {att}")
    if args.write:
        template = load_yaml(path)
        path.write_text(layout_yaml(template, res, stats))
        print(f"wrote {path}")
        robot = CableRobot.from_files(None, path)
        traj = default_trajectory(robot)
        fine = build_reference(robot, traj, np.arange(0.0, traj.period, 0.01))
        print(check_reference(robot, fine).table())
        for pr, _ in patients:
            pt = default_trajectory(pr)
            rep = check_reference(pr, build_reference(pr, pt, np.arange(0.0, pt.period, 0.01)))
            print(f"{pr.urdf_path.name}: worst margin {rep.margin.min():.2f} N, "
                  f"{'FEASIBLE' if rep.ok else 'NOT FEASIBLE'}")


if __name__ == "__main__":
    main()
