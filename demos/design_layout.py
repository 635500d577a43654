"""Design the default cable layout: the largest worst-case tension margin over the gait.

Runs :func:`mbcdr_pin.analysis.layout.design_layout` on the default leg and its task (the
cable file's ``task:``, the normative gait), prints the layout and its figures, and with
``--write`` rewrites ``cables.yaml`` (winch, bounds and cable parameters are kept from
the current file, and so are its leg sections ``task``, ``floor``, ``end_effector`` and
``roles``; a file without them gets the leg presets, its joints taken as hip, knee and
ankle). Then it checks the written layout with the exact tensionability check
(``mbcdr check``).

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
from mbcdr_pin.analysis.layout import LayoutBounds, Site, design_layout
from mbcdr_pin.analysis.leg_layout import default_sites
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.config.leg_roles import LEG_ROLES
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.model.patient import make_patient_urdf
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory

ROOT = Path(__file__).resolve().parents[1]

#: The cable file's leg sections, in the shipped file's order, with its comment.
LEG_SECTIONS = ("task", "floor", "end_effector", "roles")
LEG_COMMENT = ("# the leg presets: the normative gait, the floor, the foot's path, the "
               "hip/knee/ankle roles\n")


def with_leg_sections(template: dict) -> dict:
    """The template with its leg sections, the leg presets filling in the missing ones
    (the gait of 2.5 s, the floor found from the model, the last joint's frame as the
    end effector, the joints as hip, knee and ankle in kinematic order)."""
    joints = list(template["joints"])
    presets = {"task": {"type": "gait", "period": 2.5}, "floor": "auto",
               "end_effector": {"frame": joints[-1]},
               "roles": dict(zip(LEG_ROLES, joints))}
    out = dict(template)
    for key in LEG_SECTIONS:
        out.setdefault(key, presets[key])
    return out


def robot_from(raw: dict, path: Path, urdf: Path | None = None) -> CableRobot:
    """The robot of the cable mapping ``raw`` read from ``path`` (``urdf`` overrides
    its ``robot:``)."""
    return CableRobot.from_config(parse_config(raw, path.resolve(), robot=urdf))


def _dump(body: dict) -> str:
    return yaml.dump(body, Dumper=_Dumper, sort_keys=False, default_flow_style=None,
                     width=100) if body else ""


def layout_yaml(template: dict, comments: list[str], result, stats: str) -> str:
    """cables.yaml text: the template's comment header, robot, gravity, joints (and home,
    locked), the leg sections (task, floor, end_effector, roles), the new cables (anchors
    and attachments, the template's winch, bounds and cable keys), the controller,
    simulation and scenarios sections, and the search's figures."""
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
    top = {"robot": template["robot"], "gravity": template.get("gravity", [0, 0, -9.81]),
           "joints": template["joints"]}
    for key in ("home", "locked"):
        if key in template:
            top[key] = template[key]
    leg = {key: template[key] for key in LEG_SECTIONS if key in template}
    tail = {key: template[key] for key in ("controller", "simulation", "scenarios")
            if key in template}
    head = "".join(comments) + "".join(f"# {line}\n" for line in stats.splitlines())
    return (head + _dump(top) + (LEG_COMMENT + _dump(leg) if leg else "")
            + _dump({"cables": cables}) + _dump(tail))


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
    template = with_leg_sections(load_yaml(path))
    robot = robot_from(template, path)
    task = task_trajectory(robot)
    print(f"task: {task.kind} ({task.source})")
    t = np.linspace(0.0, task.span, args.points, endpoint=False)
    ref = build_reference(robot, task.trajectory, t)
    patients = []
    tmp = Path(tempfile.mkdtemp(prefix="mbcdr-layout-"))
    for spec in filter(None, args.patients.split(",")):
        h, mass, sex = spec.split(":")
        urdf = tmp / f"patient_{h}_{mass}_{sex}.urdf"
        make_patient_urdf(float(h), float(mass), sex, path=urdf)
        pr = robot_from(template, path, urdf)
        patients.append((pr, build_reference(pr, task_trajectory(pr).trajectory, t)))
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
        comments = []
        for line in path.read_text().splitlines(keepends=True):
            if not line.startswith("#"):
                break
            if not line.startswith(("# search:", "# worst-case margin")):
                comments.append(line)
        path.write_text(layout_yaml(template, comments, res, stats))
        print(f"wrote {path}")
        robot = CableRobot.from_files(None, path)
        task = task_trajectory(robot)
        fine = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 0.01))
        print(check_reference(robot, fine).table())
        for old, _ in patients:
            pr = CableRobot.from_files(old.urdf_path, path)  # the new layout
            pt = task_trajectory(pr)
            rep = check_reference(pr, build_reference(pr, pt.trajectory,
                                                      np.arange(0.0, pt.span, 0.01)))
            print(f"{pr.urdf_path.name}: worst margin {rep.margin.min():.2f} N, "
                  f"{'FEASIBLE' if rep.ok else 'NOT FEASIBLE'}")


if __name__ == "__main__":
    main()
