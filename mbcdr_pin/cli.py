"""The ``mbcdr`` command line. It calls the layers below and holds no physics.

Bad input (a missing file, an unknown link, a bad number, an infeasible request) prints
one line naming the file, the key and the value, and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .exceptions import MbcdrError


class _Parser(argparse.ArgumentParser):
    """argparse with exit status 2 and one line on bad arguments (its default too)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_run(args: argparse.Namespace) -> int:
    from .model import CableRobot
    from .resources import default_cables

    robot = CableRobot.from_files(args.urdf, args.cables or default_cables())
    print(robot.summary())
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mbcdr", description="Multi-body cable-driven robots: model, plan, "
                "control, simulate and show.")
    p.add_argument("--version", action="version", version=f"mbcdr-pin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="the main job: closed loop on the defaults, writes out/")
    run.add_argument("--urdf", help="URDF of the limb (default: the cables file's robot:)")
    run.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    run.set_defaults(func=_cmd_run)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MbcdrError as exc:
        print(f"mbcdr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
