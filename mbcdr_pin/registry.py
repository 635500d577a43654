"""A registry of named variants: each variant declares its name, help and keys once.

A :class:`Registry` maps names to variants (a controller, a fault, a monitor, a scenario, a
tension objective). A variant is one file that builds its declaration and calls
:meth:`Registry.register`; the command line's choices, the cable file's validation,
``--help`` and the docs tables (:func:`markdown_table`) read the registry, so nothing is
written twice.

The built-in variants are found by importing every module of the registry's packages
(``packages``) the first time the registry is read; variants outside the package register
themselves when their module is imported, or through the ``mbcdr_pin.plugins``
entry-point group (:data:`PLUGIN_GROUP`: each entry point names a module, loaded on first
use). Declarations import nothing heavy (no NumPy, no Pinocchio): ``mbcdr --help`` reads
them; what a variant needs to run is imported inside its build function.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from .exceptions import ConfigError

if TYPE_CHECKING:
    from .config.validators import Reader

__all__ = ["PLUGIN_GROUP", "Key", "Registry", "Variant", "markdown_table"]

#: Packages outside mbcdr_pin declare variants through this entry-point group.
PLUGIN_GROUP = "mbcdr_pin.plugins"

#: The value types a key can hold.
KEY_TYPES = ("float", "floats", "int", "str", "name", "bool")


@dataclass(frozen=True)
class Key:
    """One configuration key of a variant.

    Attributes:
        name: the key as written in the cable file and on the command line (``--name``).
        type: ``float``; ``floats`` (one number, or one per winch: m numbers); ``int``;
            ``str`` (one of ``choices``); ``name`` (a name the model defines, such as a
            cable: checked against the model by the caller); ``bool``.
        default: the default value, or None when another rule gives it (``default_text``
            says which).
        unit: SI unit, for the help and the errors ("" for none).
        help: one line.
        choices: the admissible strings of a ``str`` key.
        range: ``(lo, hi)``: the admissible closed interval (None: unbounded side).
        lo_open: the lower bound itself is refused (``> lo``).
        default_text: how ``--help`` and the docs give a default that is not a constant.
    """

    name: str
    type: str = "float"
    default: Any = None
    unit: str = ""
    help: str = ""
    choices: tuple[str, ...] = ()
    range: tuple[float | None, float | None] = (None, None)
    lo_open: bool = False
    default_text: str = ""

    def __post_init__(self) -> None:
        if self.type not in KEY_TYPES:
            raise ValueError(f"key {self.name}: type must be one of {KEY_TYPES}")
        if self.type == "str" and not self.choices:
            raise ValueError(f"key {self.name}: a str key lists its choices")

    @property
    def shown_default(self) -> str:
        """The default as ``--help`` and the docs give it."""
        if self.default is None:
            return self.default_text or "-"
        text = f"{self.default:g}" if isinstance(self.default, float) else str(self.default)
        return f"{text} {self.unit}".strip() if self.unit else text

    @property
    def shown_range(self) -> str:
        """The admissible values, for the docs."""
        if self.choices:
            return " | ".join(self.choices)
        lo, hi = self.range
        if lo is None and hi is None:
            return ""
        left = "-inf" if lo is None else f"{lo:g}"
        right = "inf" if hi is None else f"{hi:g}"
        return f"{'(' if self.lo_open or lo is None else '['}{left}, {right}]"

    def parse(self, rd: Reader, value: Any, key: str, m: int | None = None) -> Any:
        """``value`` validated (a ConfigError naming ``key`` otherwise): a float, an int,
        a string, a bool, or for ``floats`` an array of one or ``m`` entries."""
        lo, hi = self.range
        if self.type == "str":
            return rd.choice(value, key, self.choices)
        if self.type == "name":
            return rd.string(value, key)
        if self.type == "bool":
            return rd.boolean(value, key)
        if self.type == "int":
            return rd.integer(value, key, lo=lo, hi=hi)
        if self.type == "float":
            return rd.number(value, key, lo=lo, lo_open=self.lo_open, hi=hi, unit=self.unit)
        if m is None:
            raise ConfigError("one value per winch needs the number of winches", key=key)
        if lo not in (None, 0.0):
            raise ValueError(f"key {self.name}: a per-winch key is bounded below by 0")
        arr = rd.per_item(value, m, key, strict_positive=self.lo_open)
        if hi is not None:
            for i, v in enumerate(arr):
                if v > hi:
                    raise rd.fail(f"must be <= {hi:g} {self.unit}".rstrip(),
                                  key if arr.size == 1 or not isinstance(value, Sequence)
                                  else f"{key}[{i}]", float(v))
        return arr


@dataclass(frozen=True)
class Variant:
    """What every variant declares: its name, one line of help, its keys."""

    name: str
    help: str
    keys: tuple[Key, ...] = field(default=())

    def key(self, name: str) -> Key:
        """The declared key ``name`` (KeyError if it has none)."""
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(name)

    @property
    def key_names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)


V = TypeVar("V", bound=Variant)


class Registry(Generic[V]):
    """Variants by name, in the order of their ``order`` attribute (else registration).

    Args:
        kind: what the variants are, for messages and the docs ("controller").
        key: the key that selects one, for the errors (``--controller``).
        packages: modules whose submodules declare the built-in variants (imported the
            first time the registry is read).
        default: the name used when none is given.
    """

    def __init__(self, kind: str, key: str, packages: Sequence[str] = (),
                 default: str | None = None) -> None:
        self.kind = kind
        self.key = key
        self.packages = tuple(packages)
        self.default = default
        self._items: dict[str, V] = {}
        self._loaded = False
        self._loading = False

    # ----------------------------------------------------------------------------------
    def register(self, variant: V, *, replace: bool = False) -> V:
        """Add ``variant`` (returned, so that a module can keep it); a second variant of
        the same name is refused unless ``replace``."""
        name = variant.name
        if not name or not isinstance(name, str):
            raise ValueError(f"a {self.kind} needs a name")
        if name in self._items and not replace and self._items[name] is not variant:
            raise ValueError(f"a {self.kind} named {name!r} is already registered")
        self._items[name] = variant
        return variant

    def unregister(self, name: str) -> None:
        """Remove a variant (tests that register their own)."""
        self._items.pop(name, None)

    def get(self, name: str) -> V:
        """The variant ``name``; an unknown name raises ConfigError listing the valid ones."""
        self._load()
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise ConfigError(f"unknown {self.kind} (choose from: {', '.join(self.names())})",
                              key=self.key, value=name) from None

    def names(self) -> tuple[str, ...]:
        """The registered names, in order."""
        return tuple(v.name for v in self)

    def __iter__(self) -> Iterator[V]:
        self._load()
        items = list(self._items.values())
        return iter(sorted(items, key=lambda v: getattr(v, "order", 0.0)))

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __len__(self) -> int:
        self._load()
        return len(self._items)

    def all_keys(self) -> dict[str, Key]:
        """Every key any variant declares (a key shared by variants is declared alike)."""
        out: dict[str, Key] = {}
        for v in self:
            for k in v.keys:
                if k.name in out and out[k.name] != k:
                    raise ValueError(f"key {k.name!r} is declared differently by two "
                                     f"{self.kind}s")
                out[k.name] = k
        return out

    def users(self, key: str) -> tuple[str, ...]:
        """The variants that declare ``key``."""
        return tuple(v.name for v in self if any(k.name == key for k in v.keys))

    # ----------------------------------------------------------------------------------
    def _load(self) -> None:
        if self._loaded or self._loading:
            return
        self._loading = True
        try:
            for package in self.packages:
                pkg = importlib.import_module(package)
                for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
                    if not info.name.startswith("_"):
                        importlib.import_module(f"{package}.{info.name}")
            load_plugins()
            self._loaded = True
        finally:
            self._loading = False


_plugins_loaded = False


def load_plugins() -> None:
    """Import the modules of the :data:`PLUGIN_GROUP` entry points (once).

    The installed distributions' ``entry_points.txt`` are read directly (the same files
    :mod:`importlib.metadata` reads): importing :mod:`importlib.metadata` alone would
    double the time of ``mbcdr --help``."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for target in plugin_entry_points():
        module, _, attr = target.partition(":")
        loaded = importlib.import_module(module.strip())
        if attr.strip():
            getattr(loaded, attr.strip())


def plugin_entry_points(paths: Sequence[str] | None = None) -> list[str]:
    """The ``module[:attr]`` targets of the :data:`PLUGIN_GROUP` entry points of the
    distributions installed on ``paths`` (default ``sys.path``), each distribution once."""
    import os
    import sys

    out: list[str] = []
    seen: set[str] = set()
    header = f"[{PLUGIN_GROUP}]"
    for root in sys.path if paths is None else paths:
        try:
            entries = sorted(os.scandir(root or "."), key=lambda e: e.name)
        except OSError:
            continue
        for entry in entries:
            if not entry.name.endswith((".dist-info", ".egg-info")):
                continue
            dist = entry.name.rsplit("-", 1)[0].lower() if entry.name.endswith(
                ".dist-info") else entry.name[:-9].lower()
            try:
                with open(os.path.join(entry.path, "entry_points.txt"),
                          encoding="utf-8") as fh:
                    text = fh.read()
            except OSError:
                continue
            if header not in text or dist in seen:
                continue
            seen.add(dist)
            section = ""
            for line in text.splitlines():
                line = line.strip()
                if line.startswith("["):
                    section = line
                elif section == header and "=" in line and not line.startswith("#"):
                    out.append(line.split("=", 1)[1].strip())
    return out


def markdown_table(registry: Registry[Any]) -> str:
    """The registry as a Markdown table: one row per variant and key (name, help, key,
    type, default, unit, range or choices)."""
    lines = [f"| {registry.kind} | what it is | key | type | default | unit | values |",
             "|---|---|---|---|---|---|---|"]

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    for v in registry:
        if not v.keys:
            lines.append(f"| `{v.name}` | {cell(v.help)} | | | | | |")
        for i, k in enumerate(v.keys):
            head = f"`{v.name}` | {cell(v.help)}" if i == 0 else " | "
            lines.append(f"| {head} | `{k.name}` | {k.type} | {cell(k.shown_default)} | "
                         f"{k.unit} | {cell(k.shown_range)} |")
    return "\n".join(lines) + "\n"
