"""YAML to typed scenario, refusing anything unexpected with the key path and what is allowed.

The conversion is driven by the dataclasses' type hints in :mod:`coopmj.scenario.schema`;
the checks that involve several fields or the paper's assumptions live in
:mod:`coopmj.scenario.validate`.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeGuard, get_args, get_origin

from .errors import ScenarioError, shown
from .schema import PLANT_DEFAULTS, Scenario
from .validate import validate
from .yaml_io import parse_yaml, read_yaml

__all__ = [
    "check_key_path",
    "field_types",
    "ScenarioError",
    "apply_overrides",
    "apply_plant_defaults",
    "from_mapping",
    "load_scenario",
    "parse_yaml",
    "read_mapping",
    "set_key",
    "to_mapping",
]


def read_mapping(path: str | Path) -> Any:
    """The parsed YAML of a scenario file, unchecked beyond the bounds and rules of
    :func:`.yaml_io.read_yaml` (size, encoding, aliases, repeated keys)."""
    return read_yaml(path)


def set_key(data: dict, key: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for the key path ``a.b.c``, in place, creating missing
    (or null) sections; a section that holds a value is refused."""
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        if node.get(part) is None:
            node[part] = {}
        if not isinstance(node[part], dict):
            raise ScenarioError(key, f"{part} is not a mapping; cannot set {parts[-1]} in it")
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Set ``key.path=value`` items (values parsed as YAML) on a copy of scenario data."""
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ScenarioError("", f"override {shown(item)}; allowed: key.path=value")
        set_key(data, key, parse_yaml(text, key))
    return data


def apply_plant_defaults(data: Any) -> Any:
    """A copy of scenario data with the defaults of its plant (:data:`PLANT_DEFAULTS`) set
    for every key path it does not give; anything else returned unchanged.

    A key given as null counts as given (``robots.torque_limit: null`` keeps MuJoCo's
    motors unlimited). Missing sections are created only where the schema has a default
    for them, and a section given as something other than a mapping is left for
    :func:`from_mapping` to refuse, so the messages stay the ones without defaults.
    """
    if not isinstance(data, dict):
        return data
    plant = data.get("plant", _PLANT_FIELD.default)
    # An unknown plant gets no defaults; from_mapping refuses it with what is allowed.
    table = next((v for k, v in PLANT_DEFAULTS.items() if k == plant), None)
    if not table:
        return data
    data = copy.deepcopy(data)
    for key, value in table.items():
        node: dict = data
        cls: Any = Scenario
        *sections, leaf = key.split(".")
        for part in sections:
            if part not in node:
                f = {f.name: f for f in dataclasses.fields(cls)}[part]
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    break  # a required section: its absence is reported as such
                node[part] = {}
            if not isinstance(node[part], dict):
                break
            node, cls = node[part], typing.get_type_hints(cls)[part]
        else:
            node.setdefault(leaf, copy.deepcopy(value))
    return data


_PLANT_FIELD = {f.name: f for f in dataclasses.fields(Scenario)}["plant"]


def load_scenario(
    source: str | Path | dict,
    overrides: list[str] | None = None,
    notes: list[str] | None = None,
) -> Scenario:
    """Read a scenario from a YAML file (or an already parsed mapping), apply ``overrides``,
    and validate it fully: types, ranges, cross-field rules and the paper's Assumptions 1-2.

    Parameters
    ----------
    source
        A scenario file's path, or its already parsed mapping.
    overrides
        ``key.path=value`` items, values parsed as YAML (as ``coopmj run --set`` takes them).
        One that changes ``duration`` and not ``expect.after`` moves the expect window with
        it: ``after`` is scaled by the same factor, so a shortened trial run still checks
        its last part (a run shortened below ``after`` would otherwise be refused).
    notes
        Receives one line per such adjustment, for the user to see.

    Returns
    -------
    Scenario
        The typed scenario, every default filled in: the plant's own
        (:data:`~coopmj.scenario.schema.PLANT_DEFAULTS`) for keys neither the file nor the
        overrides give, the schema's for the rest.

    Raises
    ------
    ScenarioError
        Naming the offending key path and what is allowed; nothing runs before this passes.
    """
    data = source if isinstance(source, dict) else read_mapping(source)
    if overrides:
        if not isinstance(data, dict):
            raise ScenarioError("", "the file must hold a mapping at top level")
        given = data
        data = apply_overrides(data, overrides)
        note = _expect_follows_duration(given, data, overrides)
        if note and notes is not None:
            notes.append(note)
    scenario = from_mapping(Scenario, apply_plant_defaults(data), "")
    validate(scenario)
    return scenario


def _expect_follows_duration(given: dict, data: dict, overrides: list[str]) -> str | None:
    """Scale ``expect.after`` in ``data`` (in place) with an overridden ``duration``, unless
    an override sets it too; the note saying so, or None when nothing changed."""
    keys = {item.partition("=")[0] for item in overrides}
    if "duration" not in keys or keys & {"expect", "expect.after"}:
        return None
    old, new, expect = given.get("duration"), data.get("duration"), data.get("expect")
    if not isinstance(expect, dict):
        return None
    after = expect.get("after")
    if not (_is_number(old) and _is_number(new) and _is_number(after)) or old <= 0 or old == new:
        return None
    expect["after"] = after * new / old
    return (
        f"expect.after scaled with duration ({old:g} -> {new:g} s): {after:g} -> "
        f"{expect['after']:.4g} s"
    )


def _is_number(value: Any) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _describe(tp: Any, plural: bool = False) -> str:
    """What a value of type ``tp`` may be, in words ("a list of numbers"); ``plural``: the
    same for several of them ("lists of numbers")."""
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a, plural) for a in get_args(tp))
    if origin is list:
        return f"{'lists' if plural else 'a list'} of {_describe(get_args(tp)[0], True)}"
    if origin is dict:
        head = "mappings" if plural else "a mapping"
        return f"{head} key -> {_describe(get_args(tp)[1])}"
    if tp is Any:
        return "any values" if plural else "any value"
    if tp is type(None):
        return "null"
    if dataclasses.is_dataclass(tp):
        return "mappings" if plural else "a mapping"
    words = {
        float: ("a number", "numbers"),
        int: ("an integer", "integers"),
        bool: ("true or false", "true or false"),
        str: ("a string", "strings"),
    }
    return words[tp][plural] if tp in words else str(tp)


def _convert(tp: Any, value: Any, path: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, path)
    if origin in (typing.Union, types.UnionType):
        options = get_args(tp)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(option, value, path)
            except ScenarioError as exc:
                errors.append(exc)
        # A single real alternative reports its own, more precise error.
        if len(errors) == 1:
            raise errors[0]
        raise ScenarioError(path, f"got {shown(value)}; allowed: {_describe(tp)}")
    if origin is Literal:
        if value not in get_args(tp):
            raise ScenarioError(path, f"got {shown(value)}; allowed: {_describe(tp)}")
        return value
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(path, f"got {shown(value)}; allowed: {_describe(tp)}")
        (item,) = get_args(tp)
        return [_convert(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(path, f"got {shown(value)}; allowed: {_describe(tp)}")
        key_type, item = get_args(tp)
        for key in value:
            _convert(key_type, key, path)
        return {k: _convert(item, v, _join(path, str(k))) for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(path, f"got {shown(value)}; allowed: true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(path, f"got {shown(value)}; allowed: an integer")
        return value
    if tp is float:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise ScenarioError(path, f"got {shown(value)}; allowed: a finite number")
        return float(value)
    if tp is str:
        if not isinstance(value, str) or not value:
            raise ScenarioError(path, f"got {shown(value)}; allowed: a non-empty string")
        return value
    raise TypeError(f"unsupported field type {tp!r} at {path}")  # a schema bug, not user input


def _check_bounds(f: dataclasses.Field, value: Any, path: str) -> None:
    if value is None or not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    meta = f.metadata
    checks = [
        ("gt", lambda a, b: a > b, ">"),
        ("ge", lambda a, b: a >= b, ">="),
        ("lt", lambda a, b: a < b, "<"),
        ("le", lambda a, b: a <= b, "<="),
    ]
    for key, ok, _ in checks:
        limit = meta.get(key)
        if limit is not None and not ok(value, limit):
            allowed = " and ".join(
                f"{s} {meta[k]:g}" for k, _, s in checks if meta.get(k) is not None
            )
            raise ScenarioError(path, f"got {value:g}; allowed: {allowed}")


def from_mapping(cls: type, data: Any, path: str = "", *, root: str = "scenario") -> Any:
    """Build dataclass ``cls`` from a YAML mapping, recursively, checking keys, types, ranges.

    ``path`` is the key path of ``data`` in its file (empty at top level), ``root`` what the
    file is called in messages ("scenario", "the spec")."""
    where = path or root
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if not isinstance(data, dict):
        raise ScenarioError(
            path,
            f"got {shown(data)}; allowed: a mapping of {', '.join(fields)}"
            if path
            else f"the file holds {type(data).__name__}; allowed: a mapping at top level",
        )
    hints = typing.get_type_hints(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        key = unknown[0]
        if not isinstance(key, str) or len(key) > 40:
            key = shown(key)
        raise ScenarioError(
            _join(path, key),
            f"unknown key in {where}{_did_you_mean(key, fields)}; allowed: {', '.join(fields)}",
        )
    kwargs = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ScenarioError(sub, f"required key missing; allowed: {_describe(hints[name])}")
            continue
        value = _convert(hints[name], data[name], sub)
        _check_bounds(f, value, sub)
        kwargs[name] = value
    return cls(**kwargs)


def field_types(tp: Any) -> dict[str, Any] | None:
    """Field name -> type of a configuration section (``X | None`` unwrapped), or None when
    ``tp`` is a value, not a section."""
    if get_origin(tp) in (typing.Union, types.UnionType):
        sections = [a for a in get_args(tp) if dataclasses.is_dataclass(a)]
        tp = sections[0] if len(sections) == 1 else None
    if tp is None or not dataclasses.is_dataclass(tp):
        return None
    return typing.get_type_hints(tp)


def check_key_path(key: Any, cls: type = Scenario) -> None:
    """Refuse (:class:`ScenarioError` with ``path`` = the key) a key path such as
    ``robots.mass.spread`` that names no field of ``cls``'s vocabulary."""
    if not isinstance(key, str) or not key:
        raise ScenarioError("", f"key {shown(key)}; allowed: a key path such as robots.mass.spread")
    fields = field_types(cls)
    done: list[str] = []
    for part in key.split("."):
        if fields is None:
            raise ScenarioError(key, f"{'.'.join(done)} is a value, not a section")
        if part not in fields:
            section = ".".join(done) or "scenario"
            raise ScenarioError(
                key,
                f"unknown key {shown(part)} in {section}{_did_you_mean(part, fields)}; "
                f"allowed: {', '.join(fields)}",
            )
        done.append(part)
        fields = field_types(fields[part])


def _did_you_mean(key: str, allowed: Any) -> str:
    """ ", did you mean 'duration'?" for a near miss of an allowed key, else ""."""
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.75)
    return f", did you mean {close[0]!r}?" if close else ""


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def to_mapping(obj: Any) -> Any:
    """A config object back to plain YAML-ready data, every default filled in."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list):
        return [to_mapping(v) for v in obj]
    return obj
