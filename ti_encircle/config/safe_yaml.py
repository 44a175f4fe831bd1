"""Reading YAML that may be hostile: bounded size, depth and alias expansion; strict keys.

Every scenario file, experiment file and ``--set`` value goes through :func:`read_yaml_file` or
:func:`load_yaml_text`; dicts given to the Python API go through :func:`check_structure`. What they
refuse, they refuse with a :class:`~ti_encircle.errors.ConfigError` naming the file (or override)
and what to do:

- a file that is not UTF-8 text (random bytes, UTF-16), or larger than :data:`MAX_FILE_BYTES`;
- nesting deeper than :data:`MAX_DEPTH` (a scenario is at most 5 levels deep; without the limit a
  value 5,000 brackets deep ends in a ``RecursionError``);
- aliases that expand the document by more than :data:`MAX_ALIAS_EXPANSION` nodes (a 3 KB
  "billion laughs" file expands to 10^9 values) and recursive aliases;
- a key given twice in one mapping, block or flow (``{r: 1, r: 2}``), instead of keeping the last.

Long lists of numbers: YAML is read by a pure-Python parser, about 10,000 values a second, so
a document (not JSON) of more than :data:`MAX_YAML_BYTES` or :data:`MAX_YAML_NODES` values is
refused at once, with the advice to use ``followers.init`` (a seeded layout) instead of listing
positions. A file that is JSON (a subset of YAML: ``{"followers": {"p0": [[0, 1], ...]}}``) takes
a fast path, parsed by the JSON reader in C with the same checks (duplicate keys, depth, the
64 MiB size), so positions computed elsewhere can still be given in full.

YAML merge keys (``<<: *defaults``) are supported: the mapping takes the merged keys, and keys
given explicitly win over merged ones (YAML 1.1 merge rules). Floats written without a dot
(``1e-3``, ``2E+5``), which YAML 1.1 reads as strings, are read as numbers.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from typing import Any

import yaml
from yaml.nodes import MappingNode, SequenceNode

from ..errors import ConfigError

__all__ = ["MAX_FILE_BYTES", "MAX_DEPTH", "MAX_ALIAS_EXPANSION", "MAX_PY_NODES", "MAX_YAML_BYTES",
           "MAX_YAML_NODES", "read_yaml_file",
           "load_yaml_text", "check_structure"]

#: Largest scenario or experiment file read (bytes).
MAX_FILE_BYTES = 64 * 2**20
#: Deepest nesting of mappings and lists (a scenario needs 5).
MAX_DEPTH = 64
#: Most nodes that aliases may add to a document when expanded.
MAX_ALIAS_EXPANSION = 100_000
#: Most values (containers and scalars, shared ones counted each time) of a dict given to the API.
MAX_PY_NODES = 10_000_000
#: Largest document read by the YAML parser (JSON documents take the fast path, up to
#: :data:`MAX_FILE_BYTES`).
MAX_YAML_BYTES = 4 * 2**20
#: Most nodes (values, lists, mappings) the YAML parser composes: a few seconds of parsing.
MAX_YAML_NODES = 20_000
_LONG_LIST_ADVICE = ("for a large swarm use followers.init (a seeded layout, e.g. {distribution: "
                     "uniform_disk, radius: 20, seed: 1}) instead of listing positions, or write "
                     "the file as JSON, which is read fast")

_MERGE_TAG = "tag:yaml.org,2002:merge"
_FLOAT_NO_DOT = re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$")


class _TooDeep(Exception):
    def __init__(self, mark):
        super().__init__()
        self.mark = mark


class _TooMany(_TooDeep):
    pass


def _json_fast_path(text: str, where: str):
    """The document parsed as JSON, or ``_NOT_JSON`` (then YAML reads it). Duplicate keys and
    nesting past :data:`MAX_DEPTH` are refused as YAML would refuse them."""
    import json

    head = text.lstrip()[:1]
    if head not in ("{", "["):
        return _NOT_JSON

    def pairs(items):
        keys = [k for k, _ in items]
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise ConfigError([f"{where}: YAML syntax error: found duplicate key {dup[:40]!r}"],
                              source=where)
        return dict(items)

    if _json_depth(text) > MAX_DEPTH:
        raise ConfigError([f"{where}: nested more than {MAX_DEPTH} levels deep; a scenario needs "
                           "at most a few levels, check the brackets"], source=where)
    try:
        return json.loads(text, object_pairs_hook=pairs)  # no aliases: nothing shared, no cycles
    except ConfigError:
        raise
    except (ValueError, RecursionError):
        return _NOT_JSON


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def _json_depth(text: str) -> int:
    """Deepest bracket nesting of a JSON text (strings left out), in C-speed steps."""
    import numpy as np

    b = np.frombuffer(_JSON_STRING.sub("", text).encode("utf-8", "replace"), dtype=np.uint8)
    step = (b == 0x5B).astype(np.int32) + (b == 0x7B) - (b == 0x5D) - (b == 0x7D)
    return int(np.cumsum(step).max(initial=0))


_NOT_JSON = object()


class _Loader(yaml.SafeLoader):
    """SafeLoader with a depth limit, strict keys and dot-less floats (``1e-3``)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent, index):  # noqa: D102 - the composer's recursion, counted
        self._depth += 1
        self._nodes += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooDeep(self.peek_event().start_mark)
            if self._nodes > MAX_YAML_NODES:
                raise _TooMany(self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_NO_DOT, list("-+0123456789"))


def _mark(m) -> str:
    return f"line {m.line + 1}, column {m.column + 1}" if m is not None else "?"


def _construct_mapping(loader, node, deep=False):
    if isinstance(node, MappingNode):
        seen: dict = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE_TAG:
                continue
            try:
                key = loader.construct_object(key_node, deep=True)
                first = seen.setdefault(key, key_node)
            except TypeError:  # an unhashable key: the base constructor says so
                continue
            if first is not key_node:
                from ..core.messages import show

                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark,
                    f"found duplicate key {show(key, 40)} (first given at {_mark(first.start_mark)}); "
                    "give each key once", key_node.start_mark)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _expanded_size(root) -> tuple[int, int]:
    """(unique nodes, nodes after expanding aliases) of a composed YAML node graph.

    Iterative (no recursion); raises ValueError on a recursive alias. Merge keys count as what
    they merge.
    """
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            kids = _children(node)
            size[nid] = 1 + sum(size[id(k)] for k in kids)
            on_path.discard(nid)
            continue
        if nid in size:
            continue
        if nid in on_path:
            raise ValueError(node.start_mark)
        on_path.add(nid)
        stack.append((node, True))
        for k in _children(node):
            if id(k) in on_path:
                raise ValueError(k.start_mark)
            if id(k) not in size:
                stack.append((k, False))
    return len(size), size[id(root)]


def _children(node) -> list:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [x for kv in node.value for x in kv]
    return []


def load_yaml_text(text: str, where: str) -> Any:
    """Parse YAML text with the limits of this module.

    Parameters
    ----------
    text : str
        The document.
    where : str
        What it is, for messages: a file path or ``"override 'a.b=...'"``.

    Returns
    -------
    object
        The document (None when empty).

    Raises
    ------
    ConfigError
        Bad syntax, a duplicate key, too deep, an alias bomb; the message names ``where``.
    """
    doc = _json_fast_path(text, where)
    if doc is not _NOT_JSON:
        return doc
    if len(text) > MAX_YAML_BYTES:
        raise ConfigError([f"{where}: {len(text) / 2**20:.1f} MiB of YAML; the YAML reader takes "
                           f"minutes past {MAX_YAML_BYTES // 2**20} MiB: {_LONG_LIST_ADVICE}"],
                          source=where)
    loader = None
    try:
        loader = _Loader(text)  # its reader refuses control characters at once
        try:
            node = loader.get_single_node()
        except _TooMany as exc:
            raise ConfigError([f"{where}: {_mark(exc.mark)}: more than {MAX_YAML_NODES:,} values; "
                               f"{_LONG_LIST_ADVICE}"], source=where) from None
        except _TooDeep as exc:
            raise ConfigError([f"{where}: {_mark(exc.mark)}: nested more than {MAX_DEPTH} levels "
                               "deep; a scenario needs at most a few levels, check the brackets"],
                              source=where) from None
        if node is None:
            return None
        try:
            unique, expanded = _expanded_size(node)
        except ValueError as exc:
            raise ConfigError([f"{where}: {_mark(exc.args[0])}: a recursive alias (an anchor used "
                               "inside itself); write the value out"], source=where) from None
        if expanded - unique > MAX_ALIAS_EXPANSION:
            raise ConfigError([f"{where}: aliases (*name) expand the document from {unique:,} to "
                               f"more than {unique + MAX_ALIAS_EXPANSION:,} values (limit: "
                               f"{MAX_ALIAS_EXPANSION:,} added); write the values out or nest "
                               "fewer aliases"], source=where)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"{_mark(mark)}: " if mark else ""
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or str(exc).splitlines()[0]
        if isinstance(exc, yaml.reader.ReaderError):
            at = f"character {exc.position + 1}: "
            problem = f"{problem} (#x{exc.character:04x})" if isinstance(exc.character, int) else problem
        hint = ("" if "duplicate key" in problem else
                "; check the indentation, colons and brackets there")
        raise ConfigError([f"{where}: {at}YAML syntax error: {problem}{hint}"], source=where) from None
    finally:
        if loader is not None:
            loader.dispose()


def read_yaml_file(path: str | os.PathLike) -> Any:
    """Read and parse a YAML file (UTF-8, at most :data:`MAX_FILE_BYTES`).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    object
        The document (None when empty).

    Raises
    ------
    ConfigError
        Missing, unreadable, too large, not UTF-8 text, or see :func:`load_yaml_text`.
    """
    src = os.fspath(path)
    try:
        with open(src, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError([f"{src}: file not found"], source=src) from None
    except IsADirectoryError:
        raise ConfigError([f"{src}: is a directory; give a YAML file"], source=src) from None
    except OSError as exc:
        raise ConfigError([f"{src}: cannot read the file ({exc.strerror or exc})"], source=src) from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError([f"{src}: larger than {MAX_FILE_BYTES // 2**20} MiB; a scenario is a few "
                           "KB (use followers.init for large swarms instead of listing positions)"],
                          source=src)
    if data[:2] in (b"\xff\xfe", b"\xfe\xff") or data[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"):
        raise ConfigError([f"{src}: the file is UTF-16/UTF-32 text; save it as UTF-8"], source=src)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError([f"{src}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                           f"{exc.start}); give a YAML file saved as UTF-8"], source=src) from None
    if "\x00" in text:
        raise ConfigError([f"{src}: holds NUL bytes, so it is not a text file; give a YAML file "
                           "saved as UTF-8"], source=src)
    return load_yaml_text(text, src)


def check_structure(obj: Any, where: str = "<dict>") -> None:
    """Refuse Python data too deep, cyclic or too large (shared parts counted each time).

    Linear in the number of distinct containers (shared ones are sized once).

    Parameters
    ----------
    obj : object
        A configuration dict, override value, ...
    where : str
        For messages.

    Raises
    ------
    ConfigError
    """
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Any, int, bool]] = [(obj, 1, False)]
    while stack:
        v, depth, done = stack.pop()
        if not isinstance(v, (Mapping, list, tuple, set)):
            continue
        vid = id(v)
        kids = list(v.keys()) + list(v.values()) if isinstance(v, Mapping) else list(v)
        if done:
            size[vid] = 1 + sum(size.get(id(k), 1) if isinstance(k, (Mapping, list, tuple, set))
                                else 1 for k in kids)
            on_path.discard(vid)
            if size[vid] > MAX_PY_NODES:
                raise ConfigError([f"{where}: more than {MAX_PY_NODES:,} values (shared lists "
                                   "counted each time they are used); give a smaller structure"],
                                  source=where)
            continue
        if vid in size:
            continue
        if vid in on_path:
            raise ConfigError([f"{where}: a container that contains itself; give plain data"],
                              source=where)
        if depth > MAX_DEPTH:
            raise ConfigError([f"{where}: nested more than {MAX_DEPTH} levels deep; a scenario "
                               "needs at most a few levels"], source=where)
        on_path.add(vid)
        stack.append((v, depth, True))
        for k in kids:
            if isinstance(k, (Mapping, list, tuple, set)) and id(k) not in size:
                if id(k) in on_path:
                    raise ConfigError([f"{where}: a container that contains itself; give plain "
                                       "data"], source=where)
                stack.append((k, depth + 1, False))
