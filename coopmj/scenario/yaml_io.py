"""Reading scenario YAML that may be hostile: bounded, strict, and YAML 1.2 numbers.

A scenario file is small (the shipped ones are 1-3 kB), so anything that could make reading
it slow or large is refused before it is built into Python objects:

- the file must be a regular file of at most :data:`MAX_FILE_BYTES`, in UTF-8 (a BOM is
  allowed); ``/dev/zero``, a FIFO or a 50 MB file are refused without reading them whole;
- the parsed document may hold at most :data:`MAX_NODES` values once its aliases are
  expanded (a "billion laughs" alias bomb is a few hundred bytes that expand to 10^9
  strings), nest at most :data:`MAX_DEPTH` deep, and not refer to itself;
- a key given twice in one mapping is refused (YAML says keys are unique; PyYAML would keep
  the last one silently);
- plain scalars resolve by the YAML 1.2 core schema: ``1e6`` and ``1e-3`` are numbers (YAML
  1.1, PyYAML's default, reads them as strings), ``yes``/``on`` are strings, ``010`` is ten.

libyaml's parser is used where PyYAML was built with it (it also refuses flow nesting past
1000 levels itself); the pure-Python one otherwise, with the same rules.
"""

from __future__ import annotations

import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from .errors import ScenarioError

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "MAX_NODES", "parse_yaml", "read_text", "read_yaml"]

MAX_FILE_BYTES = 1 << 20
"""Largest scenario or sweep file read [bytes]: 1 MiB, about 400x the largest shipped one."""
MAX_NODES = 100_000
"""Most values a document may hold with its aliases expanded (a 10 000-robot list of poses
is 40 000)."""
MAX_DEPTH = 64
"""Deepest nesting of sections and lists (the schema needs 4)."""

_MERGE = "tag:yaml.org,2002:merge"

if getattr(yaml, "__with_libyaml__", False):
    from yaml.cyaml import CParser as _Parser
else:  # pragma: no cover - PyYAML built without libyaml

    class _Parser(  # type: ignore[no-redef]
        yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, yaml.composer.Composer
    ):
        def __init__(self, stream):
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)
            yaml.composer.Composer.__init__(self)


class _Core12Resolver(yaml.resolver.BaseResolver):
    """Plain scalars resolved by the YAML 1.2 core schema (plus ``<<`` merge keys)."""

    yaml_implicit_resolvers: dict = {}


for _tag, _pattern, _first in (
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
        list("-+.0123456789"),
    ),
    (_MERGE, r"^(?:<<)$", ["<"]),
):
    _Core12Resolver.add_implicit_resolver(_tag, re.compile(_pattern), _first)


class _Constructor(yaml.constructor.SafeConstructor):
    """PyYAML's safe constructor with YAML 1.2 integers and floats."""

    def construct_yaml_int(self, node):
        text = self.construct_scalar(node)
        if text.startswith("0o"):
            return int(text[2:], 8)
        if text.startswith("0x"):
            return int(text[2:], 16)
        return int(text)  # decimal, also with leading zeros (YAML 1.1 read "010" as octal 8)

    def construct_yaml_float(self, node):
        text = self.construct_scalar(node).lower()
        if text.endswith(".inf"):
            return float("-inf") if text.startswith("-") else float("inf")
        if text == ".nan":
            return float("nan")
        return float(text)


_Constructor.add_constructor("tag:yaml.org,2002:int", _Constructor.construct_yaml_int)
_Constructor.add_constructor("tag:yaml.org,2002:float", _Constructor.construct_yaml_float)


class _Loader(_Parser, _Constructor, _Core12Resolver):
    def __init__(self, stream):
        _Parser.__init__(self, stream)
        _Constructor.__init__(self)
        _Core12Resolver.__init__(self)


def read_yaml(path: str | Path) -> Any:
    """The parsed YAML of a scenario (or sweep) file, with the bounds of this module.

    Raises
    ------
    ScenarioError
        The file cannot be read, is not a regular file, is too large, is not UTF-8 text, or
        its YAML is malformed, too large expanded, too deep, or repeats a key.
    """
    return parse_yaml(read_text(path))


def read_text(path: str | Path) -> str:
    """The text of a scenario (or sweep) file: a regular file of at most
    :data:`MAX_FILE_BYTES` in UTF-8, else :class:`ScenarioError`."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError("", "cannot read it: not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise ScenarioError(
                "", f"{info.st_size} bytes; allowed: at most {MAX_FILE_BYTES} (1 MiB)"
            )
        with path.open("rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)  # the file may have grown since stat
    except OSError as exc:
        raise ScenarioError("", f"cannot read it: {exc.strerror}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError("", f"more than {MAX_FILE_BYTES} bytes; allowed: at most 1 MiB")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ScenarioError(
            "", f"not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}); allowed: UTF-8"
        ) from None
    return text


def parse_yaml(text: str, what: str = "") -> Any:
    """YAML text parsed by the rules of this module; ``what`` names it in messages (the key
    of a ``--set`` value, say), a syntax error is refused with its place.

    Raises
    ------
    ScenarioError
        Malformed, too large expanded, too deep, self-referring, or a key given twice.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(
            what, f"{len(text)} characters of YAML; allowed: at most {MAX_FILE_BYTES}"
        )
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_tree(node, what)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(what, f"not valid YAML{where}: {problem}") from None
    except RecursionError:  # the pure-Python composer on deep nesting
        raise ScenarioError(
            what, f"YAML nested too deeply; allowed: at most {MAX_DEPTH} levels"
        ) from None
    finally:
        loader.dispose()


def _check_tree(root: Node, what: str) -> None:
    """Refuse a node graph that expands past :data:`MAX_NODES`, nests past
    :data:`MAX_DEPTH`, contains itself, or has a mapping with a repeated key.

    Aliases make the graph a DAG whose expansion can be exponential in its size, so the
    expanded size is summed bottom-up with each node's size computed once; the walk is
    iterative so that depth costs no Python stack."""
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Node, str, int, bool]] = [(root, what, 1, False)]
    while stack:
        node, path, depth, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            size[key] = 1 + sum(size[id(c)] for _, c in _children(node))
            if size[key] > MAX_NODES:
                raise ScenarioError(
                    path,
                    f"expands to more than {MAX_NODES} values (through aliases); allowed: "
                    f"at most {MAX_NODES}",
                )
            continue
        if key in size:
            continue
        if key in on_path:
            raise ScenarioError(path, "refers to itself through an alias; allowed: a tree")
        if depth > MAX_DEPTH:
            raise ScenarioError(
                path, f"nested deeper than {MAX_DEPTH} levels; allowed: at most {MAX_DEPTH}"
            )
        if isinstance(node, MappingNode):
            _refuse_repeated_keys(node, path)
        on_path.add(key)
        stack.append((node, path, depth, True))
        for label, child in _children(node):
            if id(child) not in size:
                stack.append((child, _join(path, label), depth + 1, False))


def _children(node: Node) -> list[tuple[str, Node]]:
    if isinstance(node, SequenceNode):
        return [(f"[{i}]", c) for i, c in enumerate(node.value)]
    if isinstance(node, MappingNode):
        out: list[tuple[str, Node]] = []
        for k, v in node.value:
            label = k.value if isinstance(k, ScalarNode) else "?"
            out += [(f"{label}(key)", k), (label, v)]
        return out
    return []


def _refuse_repeated_keys(node: MappingNode, path: str) -> None:
    seen: dict[tuple[str, str], int] = {}
    for k, _ in node.value:
        if not isinstance(k, ScalarNode) or k.tag == _MERGE:
            continue
        line = k.start_mark.line + 1
        if (k.tag, k.value) in seen:
            raise ScenarioError(
                _join(path, k.value),
                f"given twice (lines {seen[k.tag, k.value]} and {line}); allowed: each key once",
            )
        seen[k.tag, k.value] = line


def _join(path: str, key: str) -> str:
    if key.startswith("["):
        return f"{path}{key}"
    return f"{path}.{key}" if path else key
