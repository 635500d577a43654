"""The shared validators: every YAML value and every numeric option passes through these.

Each check raises :class:`~mbcdr_pin.exceptions.ConfigError` naming the file, the key
path (``cables[2].bounds.t_min``, ``--dt``) and the value (cut to 80 characters by the
error itself). A :class:`Reader` binds the checks to one file.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError

#: Names of cables, joints in messages and result columns: letters, digits, ``_``, ``-``.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def check_mapping(raw: Any, allowed: Sequence[str], *, file: Path | str | None = None,
                  key: str = "") -> Mapping[str, Any]:
    """``raw`` as a mapping whose keys are all in ``allowed`` (``None`` is empty).

    Raises:
        ConfigError: not a mapping, or an unknown key (a typo is never ignored), naming
            the file and the key path.
    """
    raw = {} if raw is None else raw
    if not isinstance(raw, Mapping):
        raise ConfigError("expected a mapping", file=file, key=key, value=raw)
    for k in raw:
        if not isinstance(k, str) or k not in allowed:
            raise ConfigError(f"unknown key '{k}' (allowed: {', '.join(sorted(allowed))})",
                              file=file, key=f"{key}.{k}" if key else str(k))
    return raw


def number(value: Any, key: str, *, file: Path | str | None = None,
           lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           hi_open: bool = False, unit: str = "") -> float:
    """A finite real number inside ``[lo, hi]`` (open ends with ``lo_open``, ``hi_open``).

    Booleans and strings are refused, NaN and infinity too.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError("expected a number" + (f" [{unit}]" if unit else ""), file=file,
                          key=key, value=value)
    x = float(value)
    u = f" {unit}" if unit else ""
    if not math.isfinite(x):
        raise ConfigError("expected a finite number", file=file, key=key, value=value)
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise ConfigError(f"must be {'>' if lo_open else '>='} {lo:g}{u}", file=file, key=key,
                          value=value)
    if hi is not None and (x >= hi if hi_open else x > hi):
        raise ConfigError(f"must be {'<' if hi_open else '<='} {hi:g}{u}", file=file, key=key,
                          value=value)
    return x


def positive(value: Any, key: str, *, file: Path | str | None = None, unit: str = "",
             hi: float | None = None) -> float:
    """A finite number > 0 (and <= ``hi`` when given): the one positive-number check."""
    return number(value, key, file=file, lo=0.0, lo_open=True, hi=hi, unit=unit)


def nonnegative(value: Any, key: str, *, file: Path | str | None = None,
                unit: str = "") -> float:
    """A finite number >= 0."""
    return number(value, key, file=file, lo=0.0, unit=unit)


def integer(value: Any, key: str, *, file: Path | str | None = None, lo: int | None = None,
            hi: int | None = None) -> int:
    """An integer (not a bool, not a float) inside ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError("expected an integer", file=file, key=key, value=value)
    v = int(value)
    if lo is not None and v < lo:
        raise ConfigError(f"must be >= {lo}", file=file, key=key, value=value)
    if hi is not None and v > hi:
        raise ConfigError(f"must be <= {hi}", file=file, key=key, value=value)
    return v


def vector(value: Any, key: str, size: int, *, file: Path | str | None = None) -> np.ndarray:
    """A list of ``size`` finite numbers."""
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise ConfigError(f"expected a list of {size} numbers", file=file, key=key, value=value)
    if len(value) != size:
        raise ConfigError(f"expected {size} numbers, got {len(value)}", file=file, key=key,
                          value=value)
    return np.array([number(v, f"{key}[{i}]", file=file) for i, v in enumerate(value)])


def per_item(value: Any, m: int, key: str, *, file: Path | str | None = None,
             strict_positive: bool = True) -> np.ndarray:
    """One number for all m items, or a list of m numbers: > 0 (or >= 0) and finite."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        if len(value) != m:
            raise ConfigError(f"expected one number or {m} numbers (one per winch)",
                              file=file, key=key, value=value)
        items = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
    else:
        items = [(key, value)]
    check = positive if strict_positive else nonnegative
    arr = np.array([check(v, k, file=file) for k, v in items], dtype=float)
    return np.full(m, arr[0]) if arr.size == 1 else arr


def string(value: Any, key: str, *, file: Path | str | None = None) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value:
        raise ConfigError("expected a non-empty string", file=file, key=key, value=value)
    return value


def name(value: Any, key: str, *, file: Path | str | None = None) -> str:
    """A name of letters, digits, ``_`` and ``-`` (at most 64): cables, result columns."""
    s = string(value, key, file=file)
    if not NAME_PATTERN.match(s):
        raise ConfigError("a name may hold only letters, digits, '_' and '-' (at most 64)",
                          file=file, key=key, value=value)
    return s


def choice(value: Any, key: str, choices: Sequence[str], *,
           file: Path | str | None = None) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"must be one of {', '.join(choices)}", file=file, key=key,
                          value=value)
    return value


def boolean(value: Any, key: str, *, file: Path | str | None = None) -> bool:
    """``true`` or ``false``."""
    if not isinstance(value, bool):
        raise ConfigError("must be true or false", file=file, key=key, value=value)
    return value


class Reader:
    """The validators above bound to one file, for a section parser."""

    def __init__(self, file: Path | str | None) -> None:
        self.file = file

    def fail(self, reason: str, key: str, value: Any = None) -> ConfigError:
        return ConfigError(reason, file=self.file, key=key, value=value)

    def mapping(self, value: Any, key: str, required: Sequence[str] = (),
                optional: Sequence[str] = ()) -> Mapping[str, Any]:
        """A mapping with every ``required`` key and no key outside ``required + optional``.

        ``None`` (an empty YAML section) is the empty mapping when nothing is required.
        """
        if value is None and not required:
            value = {}
        if not isinstance(value, Mapping):
            raise self.fail("expected a mapping", key, value)
        # the unknown keys first: a misspelt required key is named as the typo it is
        checked = check_mapping(value, (*required, *optional), file=self.file, key=key)
        for k in required:
            if k not in value:
                raise self.fail(f"missing key '{k}'", f"{key}.{k}" if key else k)
        return checked

    def number(self, value: Any, key: str, **kw: Any) -> float:
        return number(value, key, file=self.file, **kw)

    def positive(self, value: Any, key: str, **kw: Any) -> float:
        return positive(value, key, file=self.file, **kw)

    def nonnegative(self, value: Any, key: str, **kw: Any) -> float:
        return nonnegative(value, key, file=self.file, **kw)

    def integer(self, value: Any, key: str, **kw: Any) -> int:
        return integer(value, key, file=self.file, **kw)

    def vector(self, value: Any, key: str, size: int) -> np.ndarray:
        return vector(value, key, size, file=self.file)

    def per_item(self, value: Any, m: int, key: str, **kw: Any) -> np.ndarray:
        return per_item(value, m, key, file=self.file, **kw)

    def string(self, value: Any, key: str) -> str:
        return string(value, key, file=self.file)

    def name(self, value: Any, key: str) -> str:
        return name(value, key, file=self.file)

    def choice(self, value: Any, key: str, choices: Sequence[str]) -> str:
        return choice(value, key, choices, file=self.file)

    def boolean(self, value: Any, key: str) -> bool:
        return boolean(value, key, file=self.file)

    def names(self, value: Any, key: str) -> tuple[str, ...]:
        """A non-empty list of distinct non-empty strings."""
        if not isinstance(value, Sequence) or isinstance(value, str) or not value:
            raise self.fail("expected a non-empty list of names", key, value)
        out = tuple(self.string(v, f"{key}[{i}]") for i, v in enumerate(value))
        for i, v in enumerate(out):
            if v in out[:i]:
                raise self.fail("duplicate name", f"{key}[{i}]", v)
        return out
