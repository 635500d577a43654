"""Safe YAML loading for configuration files.

:func:`load_yaml` and :func:`loads_yaml` read YAML with PyYAML's ``SafeLoader``
semantics (no Python object tags) and YAML 1.2 float rules (``5.0e4`` and ``1e-3`` are
numbers), and turn every problem into one :class:`~mbcdr_pin.exceptions.ConfigError`
line that names the file, and the line and column or the key path:

* the file is read as bytes and decoded as UTF-8 (a UTF-8 byte order mark is accepted);
* files larger than :data:`MAX_BYTES` are refused before they are parsed;
* duplicate mapping keys are refused, at any depth (PyYAML keeps the last one silently);
* nesting deeper than :data:`MAX_DEPTH` is refused on the event stream, before PyYAML's
  recursive composer sees it, and again after aliases are followed;
* aliases are bounded: at most :data:`MAX_ALIASES` alias events, and a document may
  expand to at most :data:`MAX_NODES` nodes once every alias is replaced by its target
  (a "billion laughs" file is refused after composing a few dozen shared nodes);
* recursive aliases (``&a [*a]``) are refused;
* any other exception from PyYAML becomes one line too, never a traceback.

Error messages never quote more than :data:`MAX_SHOWN` characters of a value.
"""

from __future__ import annotations

import codecs
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.reader import ReaderError

from ..exceptions import ConfigError

__all__ = ["MAX_ALIASES", "MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "MAX_SHOWN", "load_yaml",
           "loads_yaml"]

#: Largest file accepted [bytes] (1 MiB).
MAX_BYTES = 1 << 20
#: Deepest nesting of sequences and mappings accepted (also after following aliases).
MAX_DEPTH = 64
#: Largest number of alias events (``*name``) accepted in one stream.
MAX_ALIASES = 1_000
#: Largest number of nodes accepted once every alias is expanded.
MAX_NODES = 100_000
#: Longest excerpt of a value, key or PyYAML message quoted in an error [characters].
MAX_SHOWN = 80

_MERGE_TAG = "tag:yaml.org,2002:merge"
_VALUE_TAG = "tag:yaml.org,2002:value"
_LINE_BREAKS = "\r\n\x85\u2028\u2029"
_QUOTED = re.compile(r"'[^']*'|\"[^\"]*\"")


class _Loader(yaml.SafeLoader):
    """``SafeLoader`` that also reads YAML 1.2 floats (``5.0e4``, ``1e-3``).

    PyYAML implements YAML 1.1, whose float pattern requires a dot and a signed
    exponent, so ``5.0e4`` and ``1e-3`` would otherwise load as strings.
    """


# Appended after the YAML 1.1 resolvers, so it only decides what they leave as strings.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


# --------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------
def load_yaml(path: str | Path) -> Any:
    """Read and parse the YAML file ``path`` (see the module docstring for the rules).

    Returns:
        The document: mappings are ``dict``, sequences ``list``, scalars ``str``, ``int``,
        ``float``, ``bool``, ``None`` (or the other SafeLoader types: dates, bytes, sets).

    Raises:
        ConfigError: the file cannot be read, is too large, is not UTF-8, or is not
            acceptable YAML; the message is one line naming the file.
    """
    file = Path(path)
    try:
        with open(file, "rb") as stream:
            data = stream.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read the file: {exc.strerror or exc}", file=file) from None
    if len(data) > MAX_BYTES:
        try:
            size = f"{file.stat().st_size:,} bytes"
        except OSError:
            size = "more bytes"
        raise ConfigError(f"the file has {size}, more than the limit of {MAX_BYTES:,} bytes",
                          file=file)
    return loads_yaml(_decode(data, file), file=file)


def loads_yaml(text: str, file: Path | None = None) -> Any:
    """Parse the YAML document ``text``; ``file`` only names it in error messages.

    Raises:
        ConfigError: ``text`` is too large or is not acceptable YAML (one line).
    """
    if not isinstance(text, str):
        raise ConfigError(f"expected YAML text, got {type(text).__name__}", file=file)
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_BYTES:
        raise ConfigError(f"the text has {size:,} bytes, more than the limit of "
                          f"{MAX_BYTES:,} bytes", file=file)
    try:
        _check_events(text, file)
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            _check_graph(node, loader, file)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except ConfigError:
        raise
    except yaml.MarkedYAMLError as exc:
        raise ConfigError(_marked_message(exc), file=file) from None
    except ReaderError as exc:
        line, column = _line_column(text, exc.position)
        char = exc.character if isinstance(exc.character, int) else ord(exc.character)
        raise ConfigError(f"not valid YAML at line {line}, column {column}: "
                          f"character U+{char:04X} is not allowed", file=file) from None
    except Exception as exc:  # anything else from PyYAML (RecursionError, ValueError...)
        detail = _clip_message(str(exc))
        raise ConfigError(f"cannot load YAML: {type(exc).__name__}"
                          + (f": {detail}" if detail else ""), file=file) from exc


# --------------------------------------------------------------------------------------
# Bytes to text
# --------------------------------------------------------------------------------------
def _decode(data: bytes, file: Path | None) -> str:
    """``data`` decoded as UTF-8 after an optional byte order mark.

    Raises:
        ConfigError: ``not UTF-8: byte 0xe9 at line 3, column 12`` (1-based line and
            column, the column counted in characters).
    """
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        prefix = data[:exc.start].decode("utf-8")  # valid: it precedes the first error
        line, column = _line_column(prefix, len(prefix))
        raise ConfigError(f"not UTF-8: byte 0x{data[exc.start]:02x} at line {line}, "
                          f"column {column}", file=file) from None


def _line_column(text: str, index: int) -> tuple[int, int]:
    """1-based line and column of ``text[index]``, with YAML's line breaks.

    ``\\r\\n`` counts as one break; ``\\r``, ``\\x85``, U+2028 and U+2029 are breaks too.
    """
    head = text[:index].replace("\r\n", "\n")
    starts = [head.rfind(ch) for ch in _LINE_BREAKS]
    line = 1 + sum(head.count(ch) for ch in _LINE_BREAKS)
    return line, len(head) - max(starts)


# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------
def _check_events(text: str, file: Path | None) -> None:
    """Bound nesting depth, aliases and nodes on the (iterative) event stream.

    PyYAML's parser and scanner are state machines, but its composer recurses once per
    level of nesting, so the depth must be checked before anything is composed.
    """
    depth = 0
    aliases = 0
    nodes = 0
    for event in yaml.parse(text, Loader=_Loader):
        line = event.start_mark.line + 1 if event.start_mark is not None else 0
        if isinstance(event, yaml.AliasEvent):
            aliases += 1
            if aliases > MAX_ALIASES:
                raise ConfigError(f"more than {MAX_ALIASES:,} aliases (at line {line})",
                                  file=file)
            continue
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                raise ConfigError(f"nested deeper than {MAX_DEPTH} levels at line {line}",
                                  file=file)
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
        if isinstance(event, yaml.NodeEvent):  # a scalar or a collection, not an alias
            nodes += 1
            if nodes > MAX_NODES:
                raise ConfigError(f"more than {MAX_NODES:,} nodes (at line {line})",
                                  file=file)


class _Frame:
    """A collection node on the explicit stack of :func:`_check_graph`."""

    __slots__ = ("children", "height", "node", "path", "size")

    def __init__(self, node: Node, path: str, children: Iterator[tuple[Node, str]]) -> None:
        self.node = node
        self.path = path
        self.children = children
        self.size = 1  # expanded nodes so far, this one included
        self.height = 1  # levels of collections, this one included


def _check_graph(root: Node, loader: _Loader, file: Path | None) -> None:
    """Check the composed node graph before anything is constructed.

    Walks the graph depth first with an explicit stack, each distinct collection once,
    and computes its expanded size (``1 +`` the sum of its children's sizes) and height
    (levels of collections), memoised by node identity: aliased nodes are shared, so a
    small graph can stand for an enormous document. Also refuses duplicate keys in
    every mapping and recursive aliases.
    """
    if isinstance(root, ScalarNode):
        return
    done: dict[int, tuple[int, int]] = {}  # id(collection) -> (expanded size, height)
    stack = [_Frame(root, "", _children(root, "", loader, file))]
    on_stack = {id(root)}
    while stack:
        top = stack[-1]
        child = next(top.children, None)
        if child is None:
            stack.pop()
            on_stack.discard(id(top.node))
            done[id(top.node)] = (top.size, top.height)
            if stack:
                _grow(stack, top.size, top.height, top.node, top.path, file)
            continue
        node, path = child
        if isinstance(node, ScalarNode):
            _grow(stack, 1, 0, node, path, file)
        elif id(node) in on_stack:
            raise ConfigError(f"recursive alias at line {node.start_mark.line + 1}: a node "
                              "contains itself", file=file, key=_clip_path(path))
        elif id(node) in done:
            size, height = done[id(node)]
            _grow(stack, size, height, node, path, file)
        elif len(stack) >= MAX_DEPTH:
            raise ConfigError(f"nested deeper than {MAX_DEPTH} levels (following aliases) "
                              f"at line {node.start_mark.line + 1}", file=file,
                              key=_clip_path(path))
        else:
            stack.append(_Frame(node, path, _children(node, path, loader, file)))
            on_stack.add(id(node))


def _grow(stack: list[_Frame], size: int, height: int, node: Node, path: str,
          file: Path | None) -> None:
    """Add a finished child (``size`` nodes, ``height`` levels) to the top of ``stack``."""
    parent = stack[-1]
    if len(stack) + height > MAX_DEPTH:
        raise ConfigError(f"nested deeper than {MAX_DEPTH} levels (following aliases) at "
                          f"line {node.start_mark.line + 1}", file=file, key=_clip_path(path))
    parent.size += size
    parent.height = max(parent.height, height + 1)
    if parent.size > MAX_NODES:
        raise ConfigError(f"expands to more than {MAX_NODES:,} nodes through aliases "
                          f"(at line {node.start_mark.line + 1})", file=file,
                          key=_clip_path(parent.path))


def _children(node: Node, path: str, loader: _Loader,
              file: Path | None) -> Iterator[tuple[Node, str]]:
    """The child nodes of ``node`` with their key paths; checks mapping keys first."""
    if isinstance(node, SequenceNode):
        for i, item in enumerate(node.value):
            yield item, f"{path}[{i}]"
    elif isinstance(node, MappingNode):
        names = _check_keys(node, path, loader, file)
        for (key, value), name in zip(node.value, names):
            sub = f"{path}.{name}" if path else name
            yield key, sub
            yield value, sub


def _check_keys(node: MappingNode, path: str, loader: _Loader,
                file: Path | None) -> list[str]:
    """Refuse two equal keys in ``node``; return each key's text for the key path.

    Keys are compared by their constructed value, as the ``dict`` that PyYAML builds
    would compare them (``1`` and ``1.0`` collide). Merge keys (``<<``) count as keys
    named ``<<``; non-scalar keys are left to the constructor (it refuses them).
    """
    seen: dict[Any, int] = {}
    names: list[str] = []
    for key, _value in node.value:
        if not isinstance(key, ScalarNode):
            names.append("?")
            continue
        names.append(_clip(key.value, 40))
        if key.tag in (_MERGE_TAG, _VALUE_TAG):
            ident: Any = (key.tag, key.value)
        else:
            ident = loader.construct_object(key)  # scalar: built once, cached by PyYAML
        try:
            first = seen.get(ident)
        except TypeError:  # unhashable: the constructor will refuse it
            continue
        line = key.start_mark.line + 1
        if first is not None:
            where = f"{path}.{names[-1]}" if path else names[-1]
            raise ConfigError(f"duplicate key '{names[-1]}' at line {line} (first at line "
                              f"{first})", file=file, key=_clip_path(where))
        seen[ident] = line
    return names


# --------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------
def _marked_message(exc: yaml.MarkedYAMLError) -> str:
    """``not valid YAML at line N, column C: <problem>`` for a PyYAML error, one line."""
    mark = exc.problem_mark or exc.context_mark
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = _clip_message(exc.problem or exc.context or type(exc).__name__)
    if exc.problem == "second occurrence" and exc.context and exc.context_mark is not None:
        # "found duplicate anchor 'x'; first occurrence" + "second occurrence"
        first = _clip_message(exc.context.removesuffix("; first occurrence"))
        return (f"not valid YAML{where}: {first} (first occurrence at line "
                f"{exc.context_mark.line + 1})")
    if exc.problem and exc.context and exc.problem.startswith("but "):
        # "expected a single document in the stream" + "but found another document"
        return f"not valid YAML{where}: {_clip_message(exc.context)}, {problem}"
    context = ""
    if exc.problem and exc.context and exc.context_mark is not None:
        context = f" ({_clip_message(exc.context)} at line {exc.context_mark.line + 1})"
    return f"not valid YAML{where}: {problem}{context}"


def _clip(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` on one line and at most ``limit`` characters (``...`` marks a cut)."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[:limit - 3] + "..."


def _clip_message(text: str) -> str:
    """A PyYAML message on one line, each quoted value in it cut to :data:`MAX_SHOWN`."""
    def cut(match: re.Match[str]) -> str:
        quoted = match[0]
        return quoted if len(quoted) <= MAX_SHOWN else quoted[:MAX_SHOWN - 4] + "..." + quoted[0]

    return _clip(_QUOTED.sub(cut, str(text)), 2 * MAX_SHOWN)


def _clip_path(path: str, limit: int = 2 * MAX_SHOWN) -> str:
    """A key path cut from the left to ``limit`` characters (the last keys matter)."""
    return path if len(path) <= limit else "..." + path[-(limit - 3):]
