"""Tests of the safe YAML loader (``yamlio``): numbers, encoding, limits and messages."""

from __future__ import annotations

import datetime
import json
import math
import os
import re
import select
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from mbcdr_pin.config import yamlio
from mbcdr_pin.exceptions import ConfigError

load_yaml = yamlio.load_yaml
loads_yaml = yamlio.loads_yaml


def _error(text: str, file: Path | None = None) -> ConfigError:
    """The ConfigError that ``loads_yaml(text)`` raises (fails if none), checked one line."""
    with pytest.raises(ConfigError) as info:
        loads_yaml(text, file=file)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message, message
    return info.value


def _billion_laughs(levels: int = 9, width: int = 9) -> str:
    """Anchors referencing anchors: ``width ** levels`` strings from a few hundred bytes."""
    names = "abcdefghijklmnop"
    lines = [f"a: &a [{', '.join(['lol'] * width)}]"]
    for i in range(1, levels):
        lines.append(f"{names[i]}: &{names[i]} [{', '.join([f'*{names[i - 1]}'] * width)}]")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------
# Scalars written by hand: what a cable file's author gets for each spelling. PyYAML's
# SafeLoader implements YAML 1.1; the loader keeps its answers (its booleans, octals and
# sexagesimals included) and adds only the YAML 1.2 floats that YAML 1.1 leaves as strings.
# --------------------------------------------------------------------------------------
KEPT = [  # (text, value): as PyYAML's SafeLoader reads it
    ("1.5", 1.5), ("1.0e+3", 1000.0), ("-2.5e-1", -0.25), ("0.", 0.0), ("09.5", 9.5),
    (".inf", math.inf), ("-.Inf", -math.inf),
    ("7", 7), ("-0", 0), ("1_000", 1000), ("0x1F", 31), ("0b101", 5),
    ("017", 15),                                   # YAML 1.1 octal
    ("08", "08"), ("0o17", "0o17"),                # neither octal nor decimal in YAML 1.1
    ("1:30", 90), ("-1:30", -90), ("1:30.5", 90.5), ("190:20:30", 685230),  # base 60
    ("yes", True), ("No", False), ("ON", True), ("off", False), ("true", True),
    ("FALSE", False), ("y", "y"), ("n", "n"),
    ("~", None), ("null", None), ("Null", None), ("", None),
    ("2026-12-22", datetime.date(2026, 12, 22)),
    ("inf", "inf"), ("nan", "nan"), ("1e", "1e"), ("e5", "e5"), ("1e+", "1e+"),
    ("1.2.3", "1.2.3"), ("1e1.5", "1e1.5"), ("0x", "0x"), ("1,5", "1,5"), ("'1.5'", "1.5"),
    ("'5.0e4'", "5.0e4"),                          # quoted: a string in any YAML
]
ADDED = [  # (text, value): YAML 1.2 floats that YAML 1.1 reads as strings
    ("5.0e4", 5.0e4), ("1e-3", 1e-3), ("-2E+3", -2000.0), ("1e3", 1000.0),
    ("+1.5e2", 150.0), (".5e1", 5.0), ("1.e2", 100.0), ("10e-2", 0.1),
    ("1_000.5e1", 10005.0),
]


@pytest.mark.parametrize(("text", "value"), KEPT)
def test_yaml11_scalars_are_read_as_pyyaml_reads_them(text, value):
    ours = loads_yaml(f"a: {text}\n")["a"]
    assert ours == value and type(ours) is type(value)
    theirs = yaml.safe_load(f"a: {text}\n")["a"]  # PyYAML's own answer
    assert theirs == ours and type(theirs) is type(ours)


@pytest.mark.parametrize(("text", "value"), ADDED)
def test_yaml12_floats_are_numbers(text, value):
    ours = loads_yaml(f"a: {text}\n")["a"]
    assert isinstance(ours, float) and ours == pytest.approx(value, rel=1e-15)
    assert ours == float(text)                     # Python's own parser agrees
    assert yaml.safe_load(f"a: {text}\n")["a"] == text  # a string to YAML 1.1


def test_nan_is_a_float():
    for text in (".nan", ".NaN", ".NAN"):
        value = loads_yaml(f"a: {text}\n")["a"]
        assert isinstance(value, float) and math.isnan(value)


def _differences(ours, theirs, where: str = "") -> list[str]:
    """Where ``ours`` differs from PyYAML's ``theirs`` other than by a YAML 1.2 float
    (a string to PyYAML that Python's ``float`` reads as our number)."""
    if isinstance(theirs, dict) and isinstance(ours, dict):
        if list(ours) != list(theirs):
            return [f"{where}: keys {list(ours)} != {list(theirs)}"]
        return [d for k in theirs for d in _differences(ours[k], theirs[k], f"{where}.{k}")]
    if isinstance(theirs, list) and isinstance(ours, list):
        if len(ours) != len(theirs):
            return [f"{where}: {len(ours)} items != {len(theirs)}"]
        return [d for i, (a, b) in enumerate(zip(ours, theirs, strict=True))
                for d in _differences(a, b, f"{where}[{i}]")]
    if isinstance(theirs, str) and isinstance(ours, float):
        try:
            same = float(theirs) == ours and any(c in theirs for c in "eE")
        except ValueError:
            same = False
        return [] if same else [f"{where}: {ours!r} from {theirs!r}"]
    return [] if (ours == theirs and type(ours) is type(theirs)) else \
        [f"{where}: {ours!r} != {theirs!r}"]


def _repo_file(relative: str) -> Path:
    """A file of the repository."""
    return ROOT / relative


# --------------------------------------------------------------------------------------
# Values
# --------------------------------------------------------------------------------------
def test_yaml12_floats_and_safe_types():
    data = loads_yaml("a: 5.0e4\nb: 1e-3\nc: -2E+3\nd: 1.5\ne: .inf\nf: 0x1F\ng: 1e\n"
                      "h: e5\ni: '5.0e4'\nj: [1, 2.5, true, null]\n")
    assert data == {"a": 5.0e4, "b": 1e-3, "c": -2e3, "d": 1.5, "e": float("inf"), "f": 31,
                    "g": "1e", "h": "e5", "i": "5.0e4", "j": [1, 2.5, True, None]}
    assert isinstance(data["a"], float) and isinstance(data["b"], float)


@pytest.mark.parametrize("text", [
    "a: !!python/object/apply:os.system ['echo hi']\n",
    "a: !!python/name:os.system\n",
    "a: !!python/object:collections.OrderedDict {}\n",
])
def test_python_tags_refused(text):
    err = _error(text)
    assert str(err).startswith("not valid YAML at line 1, column 4: could not determine a "
                               "constructor for the tag")


@pytest.mark.parametrize("name", ["cables.yaml", "urdf/human_left_leg.yaml"])
def test_shipped_files_load_as_pyyaml_reads_them_but_the_yaml12_floats(name):
    path = _repo_file(name)
    new = load_yaml(path)
    assert _differences(new, yaml.safe_load(path.read_text(encoding="utf-8"))) == []
    assert len(new["cables"]) >= 4
    assert all(isinstance(c["cable"]["stiffness"], float) for c in new["cables"])


def test_empty_file_is_none(tmp_path):
    (tmp_path / "empty.yaml").write_bytes(b"")
    assert load_yaml(tmp_path / "empty.yaml") is None


def test_merge_keys_may_override(tmp_path):
    text = "base: &w {drum_radius: 0.025, pitch: 0.0025}\nwinch: {<<: *w, pitch: 0.003}\n"
    assert loads_yaml(text)["winch"] == {"drum_radius": 0.025, "pitch": 0.003}


# --------------------------------------------------------------------------------------
# Bytes
# --------------------------------------------------------------------------------------
def test_utf8_bom_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfname: caf\xc3\xa9\nk: 5.0e4\n")
    assert load_yaml(path) == {"name": "café", "k": 5.0e4}


def test_bad_utf8_byte_named_by_line_and_column(tmp_path):
    path = tmp_path / "latin1.yaml"
    # line 3: 11 characters (12 bytes: "ü" takes two) before the byte 0xe9
    path.write_bytes(b"robot: x\njoints: [a]\n  a: '\xc3\xbc bc \xe9'\n")
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    assert str(info.value) == f"{path}: not UTF-8: byte 0xe9 at line 3, column 12"
    assert info.value.file == str(path)


def test_bad_utf8_with_crlf_and_bom(tmp_path):
    path = tmp_path / "crlf.yaml"
    path.write_bytes(b"\xef\xbb\xbfa: 1\r\nb: 2\r\n\xff\r\n")
    with pytest.raises(ConfigError, match=r"not UTF-8: byte 0xff at line 3, column 1$"):
        load_yaml(path)


def test_control_character_refused():
    err = _error("a: 1\nb: x\x07y\n")
    assert str(err) == "not valid YAML at line 2, column 5: character U+0007 is not allowed"


def test_file_larger_than_limit_refused_before_parsing(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(b"[" * (yamlio.MAX_BYTES + 1))  # would be a nesting error if parsed
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    assert f"{yamlio.MAX_BYTES + 1:,} bytes" in str(info.value)
    assert "limit" in str(info.value) and "nested" not in str(info.value)


def test_text_larger_than_limit_refused():
    err = _error("#" * (yamlio.MAX_BYTES + 1))
    assert "more than the limit" in str(err)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the file"):
        load_yaml(tmp_path / "nope.yaml")


# --------------------------------------------------------------------------------------
# Duplicate keys
# --------------------------------------------------------------------------------------
_CABLES = """\
robot: urdf/lower_limb.urdf
joints: [hip, knee, ankle]
cables:
- name: a
  cable: {stiffness: 5.0e4, damping: 50.0}
- name: b
  cable: {stiffness: 5.0e4, damping: 50.0}
- name: c
  attachment:
    link: thigh
    along: 0.5
  cable:
    stiffness: 5.0e4
    damping: 50.0
    stiffness: 6.0e4
"""


def test_duplicate_key_named_with_path_and_lines(tmp_path):
    path = tmp_path / "cables.yaml"
    path.write_text(_CABLES, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    err = info.value
    assert err.reason == "duplicate key 'stiffness' at line 15 (first at line 13)"
    assert err.key == "cables[2].cable.stiffness"
    assert str(err) == (f"{path}: cables[2].cable.stiffness: duplicate key 'stiffness' at "
                        "line 15 (first at line 13)")


@pytest.mark.parametrize(("text", "key"), [
    ("a: 1\nb: 2\na: 3\n", "a"),
    ("x: {k: 1, k: 2}\n", "x.k"),
    ("x:\n- [1, {deep: {k: 1, k: 2}}]\n", "x[0][1].deep.k"),
    ("1: a\n1.0: b\n", "1.0"),  # equal as Python keys: the dict would keep one
    ("? !!set {a, a}\n: 1\n", "?.a"),
    ("b: &b {x: 1}\nm: {<<: *b, <<: *b}\n", "m.<<"),
])
def test_duplicate_keys_at_any_depth(text, key):
    err = _error(text)
    assert err.reason.startswith("duplicate key"), err
    assert err.key == key


# --------------------------------------------------------------------------------------
# Nesting, aliases and expansion
# --------------------------------------------------------------------------------------
def test_64_levels_accepted_65_refused():
    deep = loads_yaml("[" * 64 + "1" + "]" * 64)
    for _ in range(63):
        deep = deep[0]
    assert deep == [1]
    assert str(_error("[" * 65 + "]" * 65)) == "nested deeper than 64 levels at line 1"


def test_block_nesting_refused_with_its_line():
    text = "".join("  " * i + f"k{i}:\n" for i in range(70))
    assert str(_error(text)) == "nested deeper than 64 levels at line 65"


def test_nesting_through_aliases_refused():
    text = "a0: &a0 [1]\n" + "".join(f"a{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 80))
    err = _error(text)
    assert "nested deeper than 64 levels (following aliases)" in str(err)


def test_recursive_alias_refused():
    err = _error("a: &a [1, *a]\n")
    assert err.reason == "recursive alias at line 1: a node contains itself"
    assert err.key == "a[1]"


def test_alias_count_bounded():
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * (yamlio.MAX_ALIASES + 1)) + "]\n"
    assert str(_error(text)).startswith(f"more than {yamlio.MAX_ALIASES:,} aliases")


def test_small_expansion_accepted():
    data = loads_yaml(_billion_laughs(levels=3, width=9))  # 9 + 81 + 729 strings
    assert len(data["c"]) == 9 and data["c"][8][8] == ["lol"] * 9


def test_expansion_bounded_in_process():
    err = _error(_billion_laughs())
    assert err.reason.startswith(f"expands to more than {yamlio.MAX_NODES:,} nodes")


@pytest.mark.slow
def test_node_count_bounded():
    assert "more than 100,000 nodes" in str(_error("- 1\n" * (yamlio.MAX_NODES + 10)))


# A child process: imports the loader, says "ready", reads YAML on stdin, loads it and
# prints the outcome and the growth of its peak resident memory, as JSON.
_CHILD = r"""
import importlib, json, resource, sys
module = importlib.import_module(sys.argv[1])
from mbcdr_pin.exceptions import ConfigError
unit = 1 if sys.platform == "darwin" else 1024  # ru_maxrss: bytes on macOS, KiB on Linux
peak0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * unit
try:  # a hard guard against a runaway: 400 MB more address space than after imports
    with open("/proc/self/statm") as f:
        vm = int(f.read().split()[0]) * resource.getpagesize()
    resource.setrlimit(resource.RLIMIT_AS, (vm + 400 * 2**20, resource.RLIM_INFINITY))
except (OSError, ValueError):
    pass
print("ready", flush=True)
text = sys.stdin.read()
try:
    module.loads_yaml(text)
    outcome = {"error": None}
except ConfigError as exc:
    outcome = {"error": str(exc)}
peak1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * unit
outcome["grown"] = peak1 - peak0
print(json.dumps(outcome), flush=True)
"""


#: [s] a child whose load takes longer is a runaway: the test fails instead of hanging (a
#: guard, not a measure: the bounds are the node count and the memory)
HANG_GUARD = 60.0


def _load_in_child(text: str, timeout: float = HANG_GUARD) -> dict:
    """Load ``text`` in a fresh interpreter; ``timeout`` [s] bounds the load (not the imports).

    Returns:
        ``{"error": message or None, "grown": growth of the peak RSS [bytes]}``.
    """
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, yamlio.__name__],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 300.0)  # imports: pinocchio...
        line = proc.stdout.readline() if ready else ""
        assert line.strip() == "ready", proc.stderr.read() if proc.poll() is not None else line
        out, err = proc.communicate(text, timeout=timeout)  # the hang guard of the load
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert err == "", err
    return json.loads(out)


@pytest.mark.slow
def test_deep_nesting_refused_in_a_child_process():
    result = _load_in_child("[" * 20_000)
    assert result["error"] == "nested deeper than 64 levels at line 1"
    assert result["grown"] < 100 * 2**20


def test_billion_laughs_refused_in_a_child_process():
    text = _billion_laughs()  # 10**9 strings once expanded
    assert len(text) < 700
    result = _load_in_child(text)
    assert result["error"].startswith(f"f: expands to more than {yamlio.MAX_NODES:,} nodes")
    assert result["grown"] < 100 * 2**20


@pytest.mark.parametrize(("kind", "expected"), [
    ("aliases", "e: expands to more than 100,000 nodes"),
    ("nesting", "nested deeper than 64 levels at line 1"),
    ("merge keys", "expands to more than 100,000 nodes"),
])
def test_a_1kB_hostile_file_is_refused_before_it_expands_and_under_100MB(kind, expected):
    if kind == "aliases":  # 12 levels of 12 aliases: 12**12 ~ 9e12 nodes
        text = _billion_laughs(levels=12, width=12)
    elif kind == "nesting":  # flow sequences of mappings, never closed
        text = "k: " + "[{a: " * 200
    else:  # each mapping merges the previous one twice and lists it twice: 2**20 nodes
        text = "m0: &m0 {a: 1}\n" + "".join(
            f"m{i}: &m{i} {{<<: [*m{i - 1}, *m{i - 1}], k: [*m{i - 1}, *m{i - 1}]}}\n"
            for i in range(1, 21))
    assert len(text) <= 1020
    text += "\n#" + "-" * (1024 - len(text) - 2)  # a comment fills the kilobyte
    assert len(text.encode()) == 1024
    result = _load_in_child(text)
    assert result["error"] is not None and result["error"].startswith(expected), result
    assert result["grown"] < 100 * 2**20


# --------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------
def test_syntax_error_one_line_with_line_and_column(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("robot: x\njoints: [hip, knee\ncables: []\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    assert re.fullmatch(rf"{re.escape(str(path))}: not valid YAML at line 3, column 7: "
                        r"expected ',' or '\]', but got ':' \(while parsing a flow sequence "
                        r"at line 2\)", str(info.value)), str(info.value)


@pytest.mark.parametrize(("text", "start"), [
    ("a: b: c\n", "not valid YAML at line 1, column 5: mapping values are not allowed here"),
    ("a:\n\t- 1\n", "not valid YAML at line 2, column 1: found character '\\t' that cannot"),
    ("a: 1\n---\nb: 2\n", "not valid YAML at line 2, column 1: expected a single document"),
    ("a: *nope\n", "not valid YAML at line 1, column 4: found undefined alias 'nope'"),
    ("a: &x 1\nb: &x 2\n", "not valid YAML at line 2, column 4: found duplicate anchor 'x' (first "
                           "occurrence at line 1)"),
    ("? [1, 2]\n: x\n", "not valid YAML at line 1, column 3: found unhashable key"),
])
def test_yaml_errors_are_one_line(text, start):
    assert str(_error(text)).startswith(start)


@pytest.mark.parametrize("text", [
    "a: *" + "x" * 500 + "\n",
    "a: !!python/name:" + "x" * 500 + "\n",
    "x" * 500 + ": 1\n" + "x" * 500 + ": 2\n",
    "a: 1\nb: '" + "x" * 500 + "\n",
    "a: " + "1" * 5000 + "\n",
])
def test_messages_never_quote_more_than_80_characters_of_a_value(text):
    message = str(_error(text))
    longest = max((len(run) for run in re.findall(r"x+|1+", message)), default=0)
    assert longest <= yamlio.MAX_SHOWN, message


def test_any_other_exception_becomes_one_config_error_line(monkeypatch, tmp_path):
    def boom(self, node):
        raise RuntimeError("something inside PyYAML\nwent wrong")

    monkeypatch.setattr(yamlio._Loader, "construct_document", boom)
    path = tmp_path / "ok.yaml"
    path.write_text("a: 1\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    assert str(info.value) == (f"{path}: cannot load YAML: RuntimeError: something inside "
                               "PyYAML went wrong")


def test_huge_integer_becomes_config_error():
    assert "cannot load YAML: ValueError" in str(_error("a: " + "1" * 5000 + "\n"))
