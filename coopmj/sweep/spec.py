"""Sweep spec files: a base scenario plus axes, expanded into fully validated points.

A spec is YAML::

    base: ../mujoco_circle.yaml      # scenario file, relative to the spec file
    name: mass-uncertainty           # default: the spec file's stem; names runs/sweeps/<name>/
    description: free text           # optional
    set: {duration: 30.0, expect.after: 25.0}   # optional: key path -> value, for every point
    axes:                            # full grid: the cartesian product, first axis slowest
      robots.mass.spread: [0.0, 0.5]
      seed: [0, 1, 2]
    zip:                             # optional: groups whose lists advance together; each
      - {controller.K: [[10, 1], [20, 2]], controller.Gamma: [[5, 0.5], [10, 1]]}  # group is
                                     # one more grid dimension
    convergence:                     # optional thresholds of the convergence times; default:
      formation_error_below: 0.05    # each point's expect.formation_error_below
      centroid_error_below: 0.1      # and expect.centroid_error_below

Key paths are those of ``coopmj run --set``; a value replaces what is at that path (a whole
section if the path names one). Every point's scenario is built and validated by
:func:`coopmj.scenario.load_scenario` when the spec is loaded, so a bad value is refused
(:class:`SpecError`, one line naming the key) before anything runs.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scenario.loader import ScenarioError, load_scenario, read_mapping, set_key, to_mapping
from ..scenario.schema import Scenario

__all__ = ["Point", "Spec", "SpecError", "load_spec"]

KEYS = ("base", "name", "description", "set", "axes", "zip", "convergence")
CONVERGENCE_KEYS = ("formation_error_below", "centroid_error_below")


class SpecError(ValueError):
    """A sweep spec is refused; the message starts with the offending key path."""


@dataclass(frozen=True)
class Point:
    """One run of the sweep: its grid position, axis values and resolved scenario."""

    index: int
    key: str
    """Hash of the resolved scenario and thresholds: what resumption matches on."""
    values: dict[str, Any]
    """Axis key path -> value (as written in the spec)."""
    coords: tuple[int, ...]
    """Position along each grid dimension."""
    scenario: dict
    """The validated scenario, every default filled in (plain data, picklable)."""
    thresholds: dict[str, float | None]
    """Convergence threshold per error signal (None: no convergence time)."""


@dataclass(frozen=True)
class Spec:
    path: Path
    name: str
    base: Path
    dimensions: list[list[str]]
    """Grid dimensions in order; an axis is one key path, a zip group several."""
    levels: list[list[dict[str, Any]]]
    """Per dimension, its values in order: each a mapping key path -> value."""
    points: list[Point]
    text: str
    """The spec file as written (copied into the output)."""
    base_scenario: dict
    """The base scenario with ``set`` applied, validated, every default filled in."""

    @property
    def axis_keys(self) -> list[str]:
        return [k for dim in self.dimensions for k in dim]


def _scenario_fields(cls: type) -> dict[str, Any] | None:
    """Field name -> type of a schema section (unwrapping ``X | None``), or None for a leaf."""
    origin = typing.get_origin(cls)
    if origin in (typing.Union, types.UnionType):
        sections = [a for a in typing.get_args(cls) if dataclasses.is_dataclass(a)]
        cls = sections[0] if len(sections) == 1 else None
    if cls is None or not dataclasses.is_dataclass(cls):
        return None
    return typing.get_type_hints(cls)


def check_key_path(key: Any, where: str) -> None:
    """Refuse a key path that names no field of the scenario vocabulary."""
    if not isinstance(key, str) or not key:
        raise SpecError(f"{where}: key {key!r}; allowed: a key path such as robots.mass.spread")
    fields = _scenario_fields(Scenario)
    done = []
    for part in key.split("."):
        if fields is None:
            raise SpecError(f"{where}.{key}: {'.'.join(done)} is a value, not a section")
        if part not in fields:
            section = ".".join(done) or "scenario"
            raise SpecError(
                f"{where}.{key}: unknown key {part!r} in {section}; allowed: {', '.join(fields)}"
            )
        done.append(part)
        fields = _scenario_fields(fields[part])


def set_path(data: dict, key: str, value: Any) -> None:
    """:func:`coopmj.scenario.loader.set_key`, refusals worded for the spec."""
    try:
        set_key(data, key, value)
    except ScenarioError as exc:
        raise SpecError(f"{key}: {exc}") from None


def _mapping(value: Any, where: str, what: str) -> dict:
    if not isinstance(value, dict):
        raise SpecError(f"{where}: got {value!r}; allowed: {what}")
    return value


def _values(value: Any, where: str) -> list:
    if not isinstance(value, list) or not value:
        raise SpecError(f"{where}: got {value!r}; allowed: a non-empty list of values")
    seen = []
    for v in value:
        if v in seen:
            raise SpecError(f"{where}: value {v!r} appears twice; allowed: distinct values")
        seen.append(v)
    return value


def _dimensions(data: dict) -> list[dict[str, list]]:
    """The grid's dimensions, each a mapping key path -> values of equal length."""
    dims: list[dict[str, list]] = []
    used: set[str] = set(data.get("set") or {})

    def claim(key: str, where: str) -> None:
        check_key_path(key, where)
        if key in used:
            raise SpecError(f"{where}.{key}: given more than once (in set, axes or zip)")
        used.add(key)

    axes = _mapping(data.get("axes", {}), "axes", "a mapping key.path -> [values]")
    for key, values in axes.items():
        claim(key, "axes")
        dims.append({key: _values(values, f"axes.{key}")})
    groups = data.get("zip", [])
    if not isinstance(groups, list):
        raise SpecError(f"zip: got {groups!r}; allowed: a list of mappings key.path -> [values]")
    for g, group in enumerate(groups):
        where = f"zip[{g}]"
        group = _mapping(group, where, "a mapping key.path -> [values] (lists of equal length)")
        if not group:
            raise SpecError(f"{where}: empty; allowed: a mapping key.path -> [values]")
        for key, values in group.items():
            claim(key, where)
            _values(values, f"{where}.{key}")
        lengths = {len(v) for v in group.values()}
        if len(lengths) > 1:
            raise SpecError(f"{where}: lists of lengths {sorted(lengths)}; allowed: equal lengths")
        dims.append(group)
    if not dims:
        raise SpecError("axes: no axis; allowed: a mapping key.path -> [values] (or zip groups)")
    return dims


def _thresholds(conv: dict, scenario: dict) -> dict[str, float | None]:
    expect = scenario.get("expect") or {}
    return {key: conv.get(key, expect.get(key)) for key in CONVERGENCE_KEYS}


def _point_key(scenario: dict, thresholds: dict) -> str:
    blob = json.dumps({"scenario": scenario, "thresholds": thresholds}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in values.items())


def load_spec(path: str | Path) -> Spec:
    """Parse, check and expand a spec file; raise :class:`SpecError` on anything wrong."""
    path = Path(path)
    try:
        data = read_mapping(path)
        text = path.read_text()
    except ScenarioError as exc:
        raise SpecError(str(exc)) from None
    if not isinstance(data, dict):
        raise SpecError(f"the spec must hold a mapping at top level, got {type(data).__name__}")
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise SpecError(f"{unknown[0]}: unknown key in the spec; allowed: {', '.join(KEYS)}")
    if not isinstance(data.get("base"), str) or not data["base"]:
        raise SpecError(
            f"base: got {data.get('base')!r}; allowed: a scenario file path "
            "(relative to the spec file)"
        )
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
        raise SpecError(f"name: got {name!r}; allowed: a non-empty string without '/'")
    if not isinstance(data.get("description", ""), str):
        raise SpecError(f"description: got {data['description']!r}; allowed: a string")
    conv = _mapping(
        data.get("convergence") or {},
        "convergence",
        f"a mapping with {' and/or '.join(CONVERGENCE_KEYS)}",
    )
    for key, value in conv.items():
        if key not in CONVERGENCE_KEYS:
            raise SpecError(
                f"convergence.{key}: unknown key; allowed: {', '.join(CONVERGENCE_KEYS)}"
            )
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not value > 0
            or not math.isfinite(value)
        ):
            raise SpecError(f"convergence.{key}: got {value!r}; allowed: a number > 0")

    base_path = (path.parent / data["base"]).resolve()
    try:
        base = read_mapping(base_path)
    except ScenarioError as exc:
        raise SpecError(f"base: {exc}") from None
    if not isinstance(base, dict):
        raise SpecError(f"base: {base_path} must hold a mapping at top level")
    overrides = _mapping(data.get("set") or {}, "set", "a mapping key.path -> value")
    for key, value in overrides.items():
        check_key_path(key, "set")
        set_path(base, key, value)
    try:
        base_scenario = to_mapping(load_scenario(base))
    except ScenarioError as exc:
        # Axes may still fix it (e.g. a sweep over robots.count with per-robot lists), so a
        # base that fails alone is only refused when some point fails too.
        base_scenario = None
        base_error = exc
    dims = _dimensions(data)

    points = []
    # Each dimension contributes one of its rows; itertools.product keeps the first slowest.
    rows = [
        [{k: vals[i] for k, vals in dim.items()} for i in range(len(next(iter(dim.values()))))]
        for dim in dims
    ]
    grid = itertools.product(*[range(len(r)) for r in rows])
    for index, coords in enumerate(grid):
        combo = [rows[d][i] for d, i in enumerate(coords)]
        values = {k: v for part in combo for k, v in part.items()}
        scenario = copy.deepcopy(base)
        for key, value in values.items():
            set_path(scenario, key, value)
        try:
            resolved = to_mapping(load_scenario(scenario))
        except ScenarioError as exc:
            raise SpecError(f"point {index} ({_describe(values)}): {exc}") from None
        thresholds = _thresholds(conv, resolved)
        points.append(
            Point(index, _point_key(resolved, thresholds), values, coords, resolved, thresholds)
        )
    if base_scenario is None:
        base_scenario = {"note": f"the base alone is not valid ({base_error}); see the axes"}
    keys = [p.key for p in points]
    if len(set(keys)) != len(keys):
        dup = next(p for p in points if keys.count(p.key) > 1)
        raise SpecError(
            f"axes: point {dup.index} ({_describe(dup.values)}) resolves to the same "
            "scenario as another point; allowed: axes that change the scenario"
        )
    return Spec(path, name, base_path, [list(d) for d in dims], rows, points, text, base_scenario)
