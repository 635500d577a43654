"""Design the default cable layout: the largest worst-case tension margin over the gait.

Runs :func:`mbcdr_pin.layout.design_layout` on the default leg and the default gait
cycle, prints the layout and its figures, and with ``--write`` rewrites ``cables.yaml``
(winch, bounds and cable parameters are kept from the current file). Then it checks the
written layout with the exact tensionability check (``mbcdr check``).

    python demos/design_layout.py [--samples 1500] [--seed 0] [--write]

The human model's layout (``urdf/human_left_leg.yaml``) was made with::

    python demos/design_layout.py --cables urdf/human_left_leg.yaml --patients '' \
        --thigh left_upperleg --shank left_lowerleg \
        --toe left_foot:0.20,-0.05,0 --heel left_foot:-0.06,-0.05,0 --write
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
from mbcdr_pin.layout import LayoutBounds, Site, default_sites, design_layout
from mbcdr_pin.patient import make_patient_urdf
from mbcdr_pin.resources import default_cables
from mbcdr_pin.trajectory import build_reference, default_trajectory

ROOT = Path(__file__).resolve().parents[1]


def layout_yaml(template: dict, comments: list[str], result, stats: str) -> str:
    """cables.yaml text: the template's comment header, robot, joints, winch, bounds and
    cable keys, the new anchors and attachments, and the search's figures."""
    first = template["cables"][0]
    cables = []
    for site, anchor, attach in zip(result.sites, result.anchors, result.attachments):
        attach = {k: ([round(float(x), 4) for x in v] if isinstance(v, list) else
                      round(v, 4) if isinstance(v, float) else v) for k, v in attach.items()}
        cables.append({
            "name": site.name,
            "anchor": {"relative_to": template["joints"][0],
                       "point": [round(float(v), 4) for v in anchor]},
            "attachment": attach,
            "winch": first["winch"], "bounds": first["bounds"], "cable": first["cable"],
        })
    body = {"robot": template["robot"], "gravity": template.get("gravity", [0, 0, -9.81]),
            "joints": template["joints"], "cables": cables}
    for key in ("controller", "simulation"):
        if key in template:
            body[key] = template[key]
    head = "".join(comments) + "".join(f"# {line}\n" for line in stats.splitlines())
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
    ap.add_argument("--zmin", type=float, default=None,
                    help="lowest anchor height relative to the hip [m] (default: the floor; "
                    "-0.78 keeps anchors above the floor for patients down to 1.50 m)")
    ap.add_argument("--cables", default=None, help="the layout to redesign (default: the "
                    "shipped cables.yaml); its robot, joints, winch, bounds and cable keys stay")
    ap.add_argument("--thigh", default="thigh", help="thigh link (default: thigh)")
    ap.add_argument("--shank", default="shank", help="shank link (default: shank)")
    ap.add_argument("--toe", default="toe:0,0,0", help="toe site LINK:x,y,z (default toe:0,0,0)")
    ap.add_argument("--heel", default="heel:0,0,0",
                    help="heel site LINK:x,y,z (default heel:0,0,0)")
    ap.add_argument("--patients", default="1.50:45:female,1.50:110:male,1.95:45:female,"
                    "1.95:110:male", help="other patients the layout must serve, as "
                    "height:mass:sex,... ('' for the default patient only)")
    args = ap.parse_args()

    path = Path(args.cables) if args.cables else default_cables()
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
    def site(name: str, text: str) -> Site:
        link, xyz = text.split(":")
        return Site(name, link, "point", point=tuple(float(v) for v in xyz.split(",")))

    patterns = default_sites(args.thigh, args.shank, site("toe", args.toe),
                             site("heel", args.heel))
    bounds = LayoutBounds() if args.zmin is None else LayoutBounds(
        z=(args.zmin, LayoutBounds().z[1]))
    res = design_layout(robot, ref, patients=patients, patterns=patterns, bounds=bounds,
                        samples=args.samples, refine=args.refine, seed=args.seed,
                        progress=True)
    wall = time.perf_counter() - t0
    stats = (f"search: seed {args.seed}, {args.samples} candidates x pattern, "
             f"anchors at least {bounds.z[0]:+.2f} m from the hip height, "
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
        comments = []
        for line in path.read_text().splitlines(keepends=True):
            if not line.startswith("#"):
                break
            if not line.startswith(("# search:", "# worst-case margin")):
                comments.append(line)
        path.write_text(layout_yaml(template, comments, res, stats))
        print(f"wrote {path}")
        robot = CableRobot.from_files(None, path)
        traj = default_trajectory(robot)
        fine = build_reference(robot, traj, np.arange(0.0, traj.period, 0.01))
        print(check_reference(robot, fine).table())
        for old, _ in patients:
            pr = CableRobot.from_files(old.urdf_path, path)  # the new layout
            pt = default_trajectory(pr)
            rep = check_reference(pr, build_reference(pr, pt, np.arange(0.0, pt.period, 0.01)))
            print(f"{pr.urdf_path.name}: worst margin {rep.margin.min():.2f} N, "
                  f"{'FEASIBLE' if rep.ok else 'NOT FEASIBLE'}")


if __name__ == "__main__":
    main()
