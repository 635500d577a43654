"""``mbcdr patient``: a patient-sized leg URDF from height, mass and sex (de Leva 1996)."""

from __future__ import annotations

import argparse

from ..exceptions import ConfigError
from .common import (
    Command,
    check_output,
    exit_statuses,
    number,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    pat = command("patient", "write a patient-sized leg URDF (de Leva 1996)",
                  epilog=exit_statuses(ok="the URDF was written",
                                       refused="a height, mass, sex or side out of range, or "
                                       "an -o that cannot be written"))
    pat.add_argument("--height", type=number(), required=True, help="body height [m], 1.0-2.3")
    pat.add_argument("--mass", type=number(), required=True, help="body mass [kg], 20-250")
    pat.add_argument("--sex", required=True, help="female | male")
    pat.add_argument("--side", default="right", help="left | right (default: right)")
    pat.add_argument("-o", "--output", required=True, help="the URDF file to write")
    pat.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..model.patient import make_patient_urdf

    out = check_output("-o", args.output, "file")
    try:
        make_patient_urdf(args.height, args.mass, args.sex, args.side, path=out)
    except ConfigError as exc:  # name the command-line flag
        raise ConfigError(exc.reason, key=f"--{exc.key}" if exc.key else "",
                          value=exc.value) from exc
    print(f"wrote {out} ({args.sex}, {args.height:g} m, {args.mass:g} kg, {args.side} leg)")
    return 0
