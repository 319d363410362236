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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..fields import bound
from ..scenario.errors import ScenarioError
from ..scenario.loader import check_key_path as loader_check_key_path
from ..scenario.loader import (
    from_mapping,
    load_scenario,
    read_mapping,
    set_key,
    to_mapping,
)
from ..scenario.yaml_io import parse_yaml, read_text

__all__ = ["Point", "Spec", "SpecError", "load_spec"]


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


@dataclass(kw_only=True)
class ConvergenceCfg:
    """Thresholds of the convergence times; default: each point's own ``expect`` bounds."""

    formation_error_below: float | None = bound(None, gt=0.0)
    centroid_error_below: float | None = bound(None, gt=0.0)


@dataclass(kw_only=True)
class SpecFile:
    """A spec file as written (see the module docstring), typed and read by the scenario
    loader (:func:`coopmj.scenario.loader.from_mapping`), so that its refusals read alike."""

    base: str
    """The base scenario file, relative to the spec file."""
    name: str | None = None
    """Names ``runs/sweeps/<name>/``; default: the spec file's stem."""
    description: str | None = None
    set: dict[str, Any] | None = None
    """Key path -> value, applied to every point."""
    axes: dict[str, list[Any]] | None = None
    """Key path -> values: one grid dimension each, the first slowest."""
    zip: list[dict[str, list[Any]]] | None = None
    """Groups of key paths whose lists advance together: one grid dimension per group."""
    convergence: ConvergenceCfg | None = None


CONVERGENCE_KEYS = tuple(f.name for f in dataclasses.fields(ConvergenceCfg))


@dataclass(frozen=True)
class Spec:
    name: str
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


def check_key_path(key: Any, where: str) -> None:
    """Refuse a key path that names no field of the scenario vocabulary."""
    try:
        loader_check_key_path(key)
    except ScenarioError as exc:
        raise SpecError(f"{where}.{exc}" if exc.path else f"{where}: {exc}") from None


def set_path(data: dict, key: str, value: Any) -> None:
    """:func:`coopmj.scenario.loader.set_key`, refusals worded for the spec."""
    try:
        set_key(data, key, value)
    except ScenarioError as exc:
        raise SpecError(f"{key}: {exc}") from None


def _values(value: Any, where: str, distinct: bool = True) -> list:
    if not isinstance(value, list) or not value:
        raise SpecError(f"{where}: got {value!r}; allowed: a non-empty list of values")
    if not distinct:
        return value
    seen = []
    for v in value:
        if v in seen:
            raise SpecError(f"{where}: value {v!r} appears twice; allowed: distinct values")
        seen.append(v)
    return value


def _dimensions(data: SpecFile) -> list[dict[str, list]]:
    """The grid's dimensions, each a mapping key path -> values of equal length."""
    dims: list[dict[str, list]] = []
    used: set[str] = set(data.set or {})

    def claim(key: str, where: str) -> None:
        check_key_path(key, where)
        if key in used:
            raise SpecError(f"{where}.{key}: given more than once (in set, axes or zip)")
        used.add(key)

    axes = data.axes or {}
    for key, values in axes.items():
        claim(key, "axes")
        dims.append({key: _values(values, f"axes.{key}")})
    for g, group in enumerate(data.zip or []):
        where = f"zip[{g}]"
        if not group:
            raise SpecError(f"{where}: empty; allowed: a mapping key.path -> [values]")
        for key, values in group.items():
            claim(key, where)
            # A value may repeat in one list of a group: the group's rows must differ.
            _values(values, f"{where}.{key}", distinct=len(group) == 1)
        lengths = {len(v) for v in group.values()}
        if len(lengths) > 1:
            raise SpecError(f"{where}: lists of lengths {sorted(lengths)}; allowed: equal lengths")
        rows = [[values[i] for values in group.values()] for i in range(lengths.pop())]
        for i, row in enumerate(rows):
            if row in rows[:i]:
                raise SpecError(
                    f"{where}: row {i} repeats row {rows.index(row)}; allowed: distinct rows"
                )
        dims.append(group)
    if not dims:
        raise SpecError("axes: no axis; allowed: a mapping key.path -> [values] (or zip groups)")
    return dims


def _thresholds(conv: ConvergenceCfg, scenario: dict) -> dict[str, float | None]:
    expect = scenario.get("expect") or {}
    given = {k: getattr(conv, k) for k in CONVERGENCE_KEYS}
    return {k: expect.get(k) if given[k] is None else given[k] for k in CONVERGENCE_KEYS}


def _point_key(scenario: dict, thresholds: dict) -> str:
    blob = json.dumps({"scenario": scenario, "thresholds": thresholds}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in values.items())


def load_spec(path: str | Path) -> Spec:
    """Parse, check and expand a sweep spec file into fully validated points.

    Parameters
    ----------
    path
        The spec file (YAML, see the module docstring); its ``base`` is relative to it.

    Returns
    -------
    Spec
        The grid's dimensions and every point's resolved scenario.

    Raises
    ------
    SpecError
        On anything wrong, naming the key path, before anything runs.
    """
    path = Path(path)
    try:
        text = read_text(path)
        data = from_mapping(SpecFile, parse_yaml(text), root="the spec")
    except ScenarioError as exc:
        raise SpecError(str(exc)) from None
    if not data.base:
        raise SpecError("base: empty; allowed: a scenario file path (relative to the spec file)")
    name = path.stem if data.name is None else data.name
    if "/" in name or name in (".", ".."):
        raise SpecError(f"name: got {name!r}; allowed: a non-empty string without '/'")
    conv = data.convergence or ConvergenceCfg()

    base_path = (path.parent / data.base).resolve()
    try:
        base = read_mapping(base_path)
    except ScenarioError as exc:
        raise SpecError(f"base: {base_path}: {exc}") from None
    if not isinstance(base, dict):
        raise SpecError(f"base: {base_path} must hold a mapping at top level")
    for key, value in (data.set or {}).items():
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
    return Spec(name, [list(d) for d in dims], rows, points, text, base_scenario)
