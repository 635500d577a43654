"""Routed cables' lengths and J_c against MuJoCo's spatial tendons through the same sites.

Prints one JSON object: for every routed model of ``tests/models`` (a cable file with a
``route:``), the largest relative disagreement over seeded random postures inside the
joint limits between our cable lengths rho(theta) and MuJoCo's tendon lengths, and
between our J_c and minus MuJoCo's tendon Jacobian (its moment arms, dL/dqpos), each
relative to the largest entry of ours; the target is 1e-12 (docs/routing.md). Needs the
``bench`` extra (``pip install -e ".[bench]"``, which ``make bench`` installs).

The MuJoCo model is written as MJCF from our robot: one body per driven joint at the
joint's placement, a hinge (or slide) on its axis, the link's inertia (the kinematics need
no dynamics, but MuJoCo wants a mass); one site per point of every cable, in the body
that carries it (the winch exit and guides on a fixed link in the world body); and one
spatial tendon per cable through its sites in order, from the winch to the attachment.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _mjcf import joint_axis as _joint_axis  # noqa: E402
from _mjcf import vec as _vec  # noqa: E402
from _timing import dumps, take_markdown_option  # noqa: E402

from mbcdr_pin import CableRobot  # noqa: E402

try:
    import mujoco
except ImportError:  # pragma: no cover - the bench extra is missing
    sys.exit('bench_routed_vs_mujoco: needs MuJoCo: pip install -e ".[bench]" (or make bench)')

MODELS = HERE.parent / "tests" / "models"
TARGET = 1e-12
POSTURES = 50


def mjcf(robot: CableRobot) -> str:
    """The MJCF of ``robot``'s chain with a site at every cable point and a spatial
    tendon per cable (module docs)."""
    model = robot.model
    sites: dict[int, list[str]] = {}
    for j, cable in enumerate(robot.cables):
        for k, p in enumerate(cable.points):
            sites.setdefault(p.joint, []).append(
                f"<site name='c{j}p{k}' pos='{_vec(p.local)}' size='0.005'/>")
    children: dict[int, list[int]] = {}
    for i in range(1, model.njoints):
        children.setdefault(model.parents[i], []).append(i)
    lines = ["<mujoco model='routed_vs_mujoco'>",
             "  <option><flag contact='disable' gravity='disable'/></option>",
             "  <compiler angle='radian' autolimits='false'/>", "  <worldbody>"]
    lines += [f"    {s}" for s in sites.get(0, [])]

    def body(i: int, indent: str) -> None:
        pl = model.jointPlacements[i]
        q = pin.Quaternion(pl.rotation)
        Y = model.inertias[i]
        I3 = Y.inertia
        full = [I3[0, 0], I3[1, 1], I3[2, 2], I3[0, 1], I3[0, 2], I3[1, 2]]
        kind, axis = _joint_axis(model, i)
        lines.append(f"{indent}<body name='{model.names[i]}' pos='{_vec(pl.translation)}' "
                     f"quat='{q.w:.17g} {q.x:.17g} {q.y:.17g} {q.z:.17g}'>")
        lines.append(f"{indent}  <inertial pos='{_vec(Y.lever)}' mass='{Y.mass:.17g}' "
                     f"fullinertia='{_vec(full)}'/>")
        lines.append(f"{indent}  <joint name='{model.names[i]}' type='{kind}' "
                     f"axis='{_vec(axis)}' limited='false'/>")
        lines.extend(f"{indent}  {s}" for s in sites.get(i, []))
        for c in children.get(i, []):
            body(c, indent + "  ")
        lines.append(f"{indent}</body>")

    for c in children.get(0, []):
        body(c, "    ")
    lines += ["  </worldbody>", "  <tendon>"]
    for j, cable in enumerate(robot.cables):
        lines.append(f"    <spatial name='cable{j}'>")
        lines += [f"      <site site='c{j}p{k}'/>" for k in range(cable.n_points)]
        lines.append("    </spatial>")
    lines += ["  </tendon>", "</mujoco>"]
    return "\n".join(lines)


def compare(robot: CableRobot, postures: int = POSTURES, seed: int = 22) -> dict:
    """The largest relative disagreements of the lengths and of J_c (module docs)."""
    mjm = mujoco.MjModel.from_xml_string(mjcf(robot))
    mjd = mujoco.MjData(mjm)
    m, n = robot.n_cables, robot.n_dof
    rng = np.random.default_rng(seed)
    err_rho = err_J = 0.0
    moment = np.zeros((m, mjm.nv))
    for _ in range(postures):
        th = robot.lower + (robot.upper - robot.lower) * rng.random(n)
        mjd.qpos[:] = th
        mujoco.mj_fwdPosition(mjm, mjd)
        if mjd.ten_J.size == m * mjm.nv:
            moment[:] = np.asarray(mjd.ten_J).reshape(m, mjm.nv)
        else:                                              # sparse (MuJoCo >= 3.3)
            mujoco.mju_sparse2dense(moment, mjd.ten_J, mjm.ten_J_rownnz, mjm.ten_J_rowadr,
                                    mjm.ten_J_colind)
        rho, J = robot.cable_lengths(th), robot.cable_jacobian(th)
        err_rho = max(err_rho, float(np.max(np.abs(rho - mjd.ten_length[:m])
                                            / np.abs(rho))))
        err_J = max(err_J, float(np.max(np.abs(J + moment)) / np.max(np.abs(J))))
    return {"n": n, "m": m, "routed_cables": [c.name for c in robot.cables
                                              if c.n_points > 2],
            "postures": postures, "lengths_rel": err_rho, "J_c_rel": err_J,
            "within_target": bool(err_rho <= TARGET and err_J <= TARGET)}


def main() -> dict:
    out: dict = {"target_rel": TARGET, "mujoco": mujoco.__version__, "models": {}}
    for path in sorted(MODELS.glob("*.yaml")):
        robot = CableRobot.from_files(None, path)
        if robot.routed:
            out["models"][path.stem] = compare(robot)
    out["all_within_target"] = all(v["within_target"] for v in out["models"].values())
    return out


if __name__ == "__main__":
    take_markdown_option()
    print(dumps(main(), indent=2))
