"""``mbcdr view``: the live meshcat viewer on 127.0.0.1, playing a saved result."""

from __future__ import annotations

import argparse
from typing import Any

from .common import (
    Command,
    exit_statuses,
    integer,
)

EPILOG = exit_statuses(
    ok="the viewer played the result until Ctrl-C stopped it",
    refused="the result cannot be shown (a missing or unreadable file, no samples, arrays "
    "of the wrong shape, joint angles that are not finite), its robot cannot be loaded or "
    "names a missing mesh file, or the --port is taken")


def register(command: Command) -> None:
    """Add the command's parser."""
    view = command("view", "serve the live meshcat viewer on 127.0.0.1 and play a result "
                   "(Ctrl-C to stop)", epilog=EPILOG)
    view.add_argument("result", help="a result file written by 'mbcdr run' (result.h5, or "
                      "an earlier release's result.npz)")
    view.add_argument("--port", type=integer(1, 65535),
                      help="web port, 1-65535, used exactly: a taken port is refused "
                      "(default: 7000, or a free port the system assigns when 7000 is "
                      "taken)")
    view.add_argument("--once", action="store_true", help="play once, then hold the last "
                      "frame, instead of looping (the server still runs until Ctrl-C)")
    view.set_defaults(func=main)


def check_playable(result: Any, robot: Any, file: str | None = None) -> None:
    """Refuse a result that the viewer cannot show, before its server starts.

    It needs samples (``t``, one dimension, finite, never decreasing) and joint angles
    ``theta`` of shape (samples, joints of the robot), finite at every sample; and, when
    the file holds them, attachment points (samples, m, 3) and tensions (samples, m) for
    its m cables.

    Raises:
        ResultError: naming the file and what cannot be shown.
    """
    import numpy as np

    from ..exceptions import ResultError

    file = file or (str(result.path) if result.path is not None else None)

    def refuse(reason: str) -> ResultError:
        return ResultError(f"cannot be shown: {reason}", file=file)

    t_shape, th_shape = result.shape("t"), result.shape("theta")
    if len(t_shape) != 1:
        raise refuse(f"'t' has shape {t_shape}, expected (samples,)")
    K = t_shape[0]
    if K == 0:
        raise refuse("it holds no samples (no frames to play)")
    n = robot.n_dof
    if th_shape != (K, n):
        raise refuse(f"'theta' has shape {th_shape}, expected ({K}, {n}): one row per "
                     f"sample, one column per joint of {robot.urdf_path.name}")
    anchors = result.meta.get("anchors")
    m = len(anchors) if isinstance(anchors, list) else robot.n_cables
    for key, want in (("attach", (K, m, 3)), ("T", (K, m))):
        if key in result.arrays and result.shape(key) != want:
            raise refuse(f"'{key}' has shape {result.shape(key)}, expected {want}")
    previous = -np.inf
    for blk in result.blocks(["t", "theta"]):
        t, theta = blk.core("t"), blk.core("theta")
        bad = ~np.isfinite(t)
        if bad.any():
            raise refuse(f"the time 't' is not finite at sample {blk.start + int(np.argmax(bad))}")
        back = np.diff(np.concatenate([[previous], t])) < 0
        if back.any():
            raise refuse(f"the time 't' decreases at sample {blk.start + int(np.argmax(back))}")
        previous = float(t[-1])
        bad = ~np.isfinite(theta).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            every = " (at every sample)" if blk.start == 0 and bad.all() and blk.stop == K \
                else ""
            raise refuse(f"the joint angles 'theta' are not finite at t = {float(t[k]):.4g} s"
                         f"{every}")


def main(args: argparse.Namespace) -> int:
    from ..sim.result import Result
    from ..viz.live import serve
    from ..viz.scene import require_meshes, robot_for_result

    result = Result.load(args.result)
    robot = robot_for_result(result)
    check_playable(result, robot, args.result)
    require_meshes(robot)
    serve(args.result, port=args.port, loop=not args.once, robot=robot)
    return 0
