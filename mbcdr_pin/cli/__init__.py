"""The ``mbcdr`` command line. It calls the layers below and holds no physics.

One module per command (``run``, ``check``, ``faults``, ``patient``, ``view``, ``sweep``,
``design``, ``workspace``, ``emulator``, ``control``), each with a ``register(command)``
that adds its parser and a ``main(args)`` that runs it. Every command follows one
exit-status policy
(:data:`~mbcdr_pin.cli.common.EXIT_STATUS`, also in ``--help`` and the README), and its
own ``--help`` says what each status means for it
(:func:`~mbcdr_pin.cli.common.exit_statuses`). A non-zero status prints one line on
stderr that names the cause: the file, key and value, or the time, cable and figure.
Nothing heavy is imported before a command needs it: ``mbcdr --help`` loads none of
Pinocchio, SciPy, Matplotlib, meshcat or yourdfpy, and ``mbcdr patient`` only yourdfpy
(which writes the URDF, and brings SciPy through trimesh);
``benchmarks/bench_startup.py`` measures both.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from importlib import import_module
from typing import Any

from .. import __version__
from ..exceptions import MbcdrError, RefusedError
from .common import EXIT_STATUS, CheckFailed, _Parser

__all__ = ["COMMANDS", "EXIT_STATUS", "build_parser", "main"]

#: The commands, in the order of ``--help``.
COMMANDS = ("run", "check", "faults", "patient", "view", "sweep", "design", "workspace",
            "emulator", "control")


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """The raw description, and the options' help wrapped without breaking a hyphenated
    name (``patient-alone``) across two lines."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mbcdr", description="Multi-body cable-driven robots: model, plan, "
                "control, simulate and show.", epilog=EXIT_STATUS,
                formatter_class=_Formatter)
    p.add_argument("--version", action="version", version=f"mbcdr-pin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, help_text: str, *, epilog: str = EXIT_STATUS, **kw: Any) \
            -> argparse.ArgumentParser:
        """A command's parser; ``epilog``: its own exit statuses (``exit_statuses``)."""
        return sub.add_parser(name, help=help_text, epilog=epilog,
                              formatter_class=_Formatter, **kw)

    for name in COMMANDS:  # each module is light: the heavy imports are inside main()
        import_module(f".{name}", __name__).register(command)
    return p


def _one_line_warnings(message: Warning | str, category: type[Warning], filename: str,
                       lineno: int, line: str | None = None) -> str:
    return f"mbcdr: warning: {' '.join(str(message).split())}\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else map(str, argv))  # provenance
    except SystemExit as exc:  # --help, --version, or bad arguments (one line, status 2)
        return int(exc.code) if isinstance(exc.code, int) else 2
    warnings.formatwarning = _one_line_warnings  # type: ignore[assignment]
    prog = f"mbcdr {args.command}"
    try:
        return int(args.func(args))
    except CheckFailed as exc:
        print(f"{prog}: check failed: {exc}", file=sys.stderr)
        return 1
    except MbcdrError as exc:
        kind = "refused" if isinstance(exc, RefusedError) else "error"
        print(f"{prog}: {kind}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable output, unreadable input
        name = exc.filename if exc.filename is not None else ""
        print(f"{prog}: error: {name}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - a bug: one line, and the traceback on demand
        if os.environ.get("MBCDR_DEBUG"):
            raise
        print(f"{prog}: internal error ({type(exc).__name__}: "
              f"{' '.join(str(exc).split())[:200]}); set MBCDR_DEBUG=1 for the traceback",
              file=sys.stderr)
        return 3
