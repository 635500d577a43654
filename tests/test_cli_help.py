"""Each command's ``--help`` states its own exit statuses, and ``view --port``'s help says
what the code does."""

from __future__ import annotations

import argparse
import re

import pytest

from mbcdr_pin.cli import COMMANDS, build_parser

#: The commands that finish with status 1 when their result fails a check.
CAN_FAIL = {"run", "check", "faults", "sweep", "design", "workspace", "control"}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _statuses(epilog: str) -> list[str]:
    return re.findall(r"^  (\d+) ", epilog, flags=re.M)


@pytest.mark.parametrize("name", COMMANDS)
def test_each_command_states_its_own_exit_statuses(name: str) -> None:
    epilog = _subparsers()[name].epilog or ""
    assert epilog.startswith("exit status:"), epilog
    expected = ["0", "1", "2", "3", "130"] if name in CAN_FAIL else ["0", "2", "3", "130"]
    assert _statuses(epilog) == expected, epilog
    assert epilog.rstrip().endswith("A non-zero status prints one line naming the cause.")


def test_no_two_commands_share_an_epilog() -> None:
    epilogs = {name: p.epilog for name, p in _subparsers().items()}
    assert len(set(epilogs.values())) == len(epilogs), epilogs


def test_each_epilog_names_what_its_command_refuses() -> None:
    sub = _subparsers()
    for name, words in {"check": ["--json", "not tensionable"], "run": ["--out", "--force"],
                        "view": ["--port", "mesh"], "sweep": ["--resume", "--scheduler"],
                        "patient": ["-o"], "design": ["frame", "-o"],
                        "workspace": ["--joints", "--out"]}.items():
        flat = " ".join((sub[name].epilog or "").split())
        for w in words:
            assert w in flat, (name, w, flat)


def test_view_port_help_is_the_code_s_default() -> None:
    from mbcdr_pin.viz.live import DEFAULT_PORT

    port = next(a for a in _subparsers()["view"]._actions if "--port" in a.option_strings)
    text = " ".join((port.help or "").split())
    assert port.default is None  # none given: the viewer chooses (LiveViewer)
    assert f"default: {DEFAULT_PORT}, or a free port the system assigns" in text, text
    assert "used exactly" in text
