"""One cable layout for several patients at once, in the leg's default design frame.

``mbcdr design`` finds a layout for one patient and one motion; this demo runs the same
search (:func:`mbcdr_pin.analysis.design.design_layout`, SciPy's differential evolution
over the leg's default frame, :mod:`mbcdr_pin.analysis.leg_frame`) on the default patient
and several others together, so that one layout serves them all (the worst margin over
every patient counts, and the cuffs sit on the skin of the largest). It writes the
layout (``-o``; the base file's sections kept) and checks it on every patient with the
exact tensionability check (``mbcdr check``).

    python demos/design_layout.py [--patients 1.50:45:female,1.95:110:male] \
        [--seed 0] [--time-limit 120] [-o layout.yaml]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.design import SearchSettings, design_layout
from mbcdr_pin.analysis.leg_frame import leg_frame
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.config.frame import DesignFrame
from mbcdr_pin.config.layout_file import write_layout
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.model.patient import make_patient_urdf
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory


def common_frame(robots: list[CableRobot]) -> DesignFrame:
    """The leg frame of the first robot, with each cuff's offset the largest of every
    patient's (the cuff on the skin of the thickest segment)."""
    frames = [leg_frame(r) for r in robots]
    if any(f is None for f in frames):
        raise SystemExit("the cable file has no leg roles: use mbcdr design --frame")
    first = frames[0]
    assert first is not None
    cables = []
    for i, cf in enumerate(first.cables):
        att = cf.attachment
        if att is not None:
            widest = max((f.cables[i].attachment for f in frames if f is not None),
                         key=lambda a: float(np.linalg.norm(a.lo)) if a is not None else 0.0)
            att = widest
        cables.append(replace(cf, attachment=att))
    return replace(first, cables=tuple(cables),
                   source=first.source + ", cuffs on the largest patient's skin")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--patients", default="1.50:45:female,1.50:110:male,1.95:45:female,"
                    "1.95:110:male", help="other patients the layout must serve, as "
                    "height:mass:sex,... ('' for the default patient only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=120.0, help="search time [s]")
    ap.add_argument("--samples", type=int, default=60, help="samples per patient's cycle")
    ap.add_argument("--cables", default=None, help="the base layout (default: the shipped "
                    "cables.yaml); its robot, joints, winch, bounds and cable keys stay")
    ap.add_argument("-o", "--output", default=None, help="write the layout here")
    args = ap.parse_args()

    base = Path(args.cables) if args.cables else default_cables()
    robot = CableRobot.from_files(None, base)
    task = task_trajectory(robot)
    print(f"task: {task.kind} ({task.source})")
    t = np.linspace(0.0, task.span, args.samples, endpoint=False)
    t_check = np.arange(0.0, task.span, 0.01)
    tmp = Path(tempfile.mkdtemp(prefix="mbcdr-layout-"))
    cases = []
    for spec in filter(None, args.patients.split(",")):
        h, mass, sex = spec.split(":")
        urdf = tmp / f"patient_{h}_{mass}_{sex}.urdf"
        make_patient_urdf(float(h), float(mass), sex, path=urdf)
        pr = CableRobot.from_files(urdf, base)
        cases.append((pr, build_reference(pr, task_trajectory(pr).trajectory, t)))
    frame = common_frame([robot, *[r for r, _ in cases]])
    t0 = time.perf_counter()
    res = design_layout(robot, build_reference(robot, task.trajectory, t), frame,
                        cases=cases, search=SearchSettings(seed=args.seed,
                                                           time_limit=args.time_limit))
    print(f"search: seed {res.seed}, {res.evaluations} evaluations, "
          f"{time.perf_counter() - t0:.0f} s ({res.stopped}); worst-case margin "
          f"{res.margin:.2f} N over {1 + len(cases)} patients"
          + ("" if res.feasible else f"; NOT FEASIBLE: {res.binding}"))
    for j, name in enumerate(res.names):
        print(f"  {name:<12s} anchor {res.anchor_entry(j)}  attachment {res.attachments[j]}")
    if args.output:
        entries = [{"anchor": res.anchor_entry(j), "attachment": res.attachments[j],
                    "route": res.routes[j] if res.routes else None}
                   for j in range(len(res.names))]
        header = [f"One layout for the default patient and {args.patients or 'no other'} "
                  "(demos/design_layout.py).",
                  f"search: seed {res.seed}, {res.evaluations} evaluations, "
                  f"{res.seconds:.0f} s; worst-case margin {res.margin:.2f} N"]
        out = write_layout(args.output, load_yaml(base), entries, header,
                           robot=robot.urdf_path)
        print(f"wrote {out}")
        for r in [robot, *[c[0] for c in cases]]:
            pr = CableRobot.from_files(r.urdf_path, out)
            rep = check_reference(pr, build_reference(pr, task_trajectory(pr).trajectory,
                                                      t_check))
            print(f"{pr.urdf_path.name}: worst margin {rep.margin.min():.2f} N, "
                  f"{'FEASIBLE' if rep.ok else 'NOT FEASIBLE'}")


if __name__ == "__main__":
    main()
