"""``mbcdr view``: the live meshcat viewer on 127.0.0.1, playing a saved result."""

from __future__ import annotations

import argparse

from .common import (
    Command,
    integer,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    view = command("view", "serve the live meshcat viewer on 127.0.0.1 and play a result "
                   "(Ctrl-C to stop)")
    view.add_argument("result", help="a result file written by 'mbcdr run' (result.h5, or "
                      "an earlier release's result.npz)")
    view.add_argument("--port", type=integer(1, 65535),
                      help="web port, 1-65535 (default: the first free one from 7000)")
    view.add_argument("--once", action="store_true", help="play once instead of looping")
    view.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..viz.live import serve

    serve(args.result, port=args.port, loop=not args.once)
    return 0
