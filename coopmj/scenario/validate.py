"""Checks that involve several fields, and the paper's assumptions, before anything runs."""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from ..control.graph import GraphError, make_graph
from ..control.reference import AssumptionError, Trajectory, check_assumption2, check_times
from ..kernels.records import KNEE
from .build import make_trajectory
from .errors import ScenarioError, check_timed_robot, shown
from .limits import check_limits
from .network import per_link_delays, validate_network
from .schema import DisturbanceCfg, PayloadCfg, Scenario

__all__ = ["validate"]


def _per_robot(value, count: int, path: str, ge: float | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(count, arr[0])
    if arr.shape != (count,):
        raise ScenarioError(
            path, f"has {arr.size} values; allowed: a scalar or one per robot ({count})"
        )
    if ge is not None and np.any(arr < ge):
        k = int(np.flatnonzero(arr < ge)[0])
        raise ScenarioError(
            f"{path}[{k}]" if np.ndim(value) else path, f"got {arr[k]:g}; allowed: >= {ge:g}"
        )
    return arr


def _rows(rows, width: int, count: int | None, path: str, what: str) -> None:
    if count is not None and len(rows) != count:
        raise ScenarioError(
            path, f"has {len(rows)} entries; allowed: one {what} per robot ({count})"
        )
    for k, row in enumerate(rows):
        if len(row) != width:
            raise ScenarioError(f"{path}[{k}]", f"has {len(row)} numbers; allowed: {what}")


def _estimate_bounds(s: Scenario) -> None:
    """The projection box of (19): [lo, hi] with 0 < lo < hi per parameter, holding the
    initial estimate (projection keeps a_hat in the box only if it starts there)."""
    box = s.controller.estimate_bounds
    if box is None:
        return
    initial = s.controller.initial_estimates
    for name, unit in (("mass", "kg"), ("inertia", "kg m^2")):
        path = f"controller.estimate_bounds.{name}"
        pair = getattr(box, name)
        if len(pair) != 2 or not 0 < pair[0] < pair[1]:
            raise ScenarioError(
                path, f"got {shown(pair)}; allowed: [lo, hi] [{unit}] with 0 < lo < hi"
            )
        a0 = getattr(initial, name)
        if not pair[0] <= a0 <= pair[1]:
            raise ScenarioError(
                path,
                f"[{pair[0]:g}, {pair[1]:g}] does not hold controller.initial_estimates.{name} "
                f"({a0:g}); allowed: lo <= initial estimate <= hi",
            )


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def _name(s: Scenario) -> None:
    """The name becomes a directory (``runs/<name>-<time>``) and a file name: one path
    component of safe characters, so it can neither escape ``runs/`` nor break a shell."""
    if not _NAME.fullmatch(s.name):
        raise ScenarioError(
            "name",
            f"got {shown(s.name)}; allowed: 1-100 letters, digits, '.', '_' or '-', "
            f"starting with a letter or digit",
        )


def _slots(s: Scenario) -> None:
    """Custom formation slots must be distinct: two robots cannot hold one place."""
    offsets = np.asarray(s.formation.offsets, dtype=float)
    gaps = np.hypot(*(offsets[:, None, :] - offsets[None, :, :]).transpose(2, 0, 1))
    gaps[np.diag_indices(len(offsets))] = np.inf
    i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
    if gaps[i, j] < 1e-6:
        raise ScenarioError(
            f"formation.offsets[{max(i, j)}]",
            f"coincides with formation.offsets[{min(i, j)}]; allowed: distinct slots",
        )


def _events(s: Scenario) -> None:
    """Pushes and payload changes: MuJoCo only, a robot that exists, within the run."""
    m = s.robots.count
    listed: tuple[tuple[str, Sequence[DisturbanceCfg | PayloadCfg]], ...] = (
        ("disturbances", s.disturbances),
        ("payload", s.payload),
    )
    for key, events in listed:
        if events and s.plant != "mujoco":
            raise ScenarioError(
                key, "act on the MuJoCo plant only; allowed with plant: ideal: [] (none)"
            )
        for k, e in enumerate(events):
            check_timed_robot(f"{key}[{k}]", e.robot, e.at, m, s.duration)
    for k, d in enumerate(s.disturbances):
        if len(d.force) != 2:
            raise ScenarioError(
                f"disturbances[{k}].force", f"got {shown(d.force)}; allowed: [fx, fy] in N"
            )


def validate(s: Scenario) -> None:
    """Raise :class:`ScenarioError` (with the key path) for anything the run cannot honour."""
    _name(s)
    check_limits(s)  # before anything is allocated from the scenario's numbers
    m = s.robots.count
    if len(s.controller.K) != 2 or min(s.controller.K) <= 0:
        raise ScenarioError(
            "controller.K",
            f"got {shown(s.controller.K)}; allowed: two numbers > 0 (diagonal of K_j)",
        )
    if len(s.controller.Gamma) != 2 or min(s.controller.Gamma) <= 0:
        raise ScenarioError(
            "controller.Gamma",
            f"got {shown(s.controller.Gamma)}; allowed: two numbers > 0 (diagonal of Gamma_j)",
        )
    _estimate_bounds(s)
    mu = _per_robot(s.controller.mu, m, "controller.mu", ge=0.0)
    if not mu.sum() > 0:
        raise ScenarioError(
            "controller.mu", "all zero; allowed: mu_j >= 0 with sum(mu) > 0 (Lemma 3)"
        )
    if not per_link_delays(s):  # per link: checked with the network model's keys
        delays = _per_robot(s.graph.delays, m, "graph.delays", ge=0.0)
        if delays.max() >= s.duration:
            k = int(delays.argmax())
            raise ScenarioError(
                f"graph.delays[{k}]" if np.ndim(s.graph.delays) else "graph.delays",
                f"got {delays[k]:g}; allowed: < duration ({s.duration:g}), or no message would "
                f"ever arrive",
            )
    if len(s.trajectory.center) != 2:
        raise ScenarioError("trajectory.center", "allowed: [x, y]")
    if s.robots.initial.poses is not None:
        _rows(s.robots.initial.poses, 3, m, "robots.initial.poses", "[x, y, theta]")
    if s.formation.shape == "custom":
        if s.formation.offsets is None:
            raise ScenarioError(
                "formation.offsets",
                "missing; allowed: [[x, y], ...] one per robot (required when shape is custom)",
            )
        _rows(s.formation.offsets, 2, m, "formation.offsets", "[x, y]")
        _slots(s)
    elif s.formation.offsets is not None:
        raise ScenarioError(
            "formation.offsets", f"only allowed with shape: custom (shape is {s.formation.shape})"
        )

    if s.graph.topology == "custom":
        if not s.graph.edges:
            raise ScenarioError(
                "graph.edges",
                "missing; allowed: [[i, j, weight], ...] (required when topology is custom)",
            )
        _rows(s.graph.edges, 3, None, "graph.edges", "[i, j, weight]")
        for k, (i, j, _) in enumerate(s.graph.edges):
            for end in (i, j):
                if end != int(end) or not 0 <= end < m:
                    raise ScenarioError(
                        f"graph.edges[{k}]", f"robot index {end:g}; allowed: integers 0..{m - 1}"
                    )
    elif s.graph.edges is not None:
        raise ScenarioError(
            "graph.edges", f"only allowed with topology: custom (topology is {s.graph.topology})"
        )
    try:
        graph = make_graph(s.graph.topology, m, s.graph.weight, s.graph.edges)
        graph.validate(mu)
    except GraphError as exc:
        raise ScenarioError("graph", str(exc)) from None
    validate_network(s, graph)

    if s.control_dt > s.duration:
        raise ScenarioError(
            "control_dt", f"got {s.control_dt:g}; allowed: <= duration ({s.duration:g})"
        )
    if s.record_dt is not None and not s.control_dt <= s.record_dt <= s.duration:
        raise ScenarioError(
            "record_dt",
            f"got {s.record_dt:g}; allowed: >= control_dt ({s.control_dt:g}) and <= "
            f"duration ({s.duration:g})",
        )
    if s.plant == "mujoco":
        ratio = s.control_dt / s.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ScenarioError(
                "control_dt",
                f"got {s.control_dt:g}; allowed: a multiple of physics_dt ({s.physics_dt:g})",
            )
    if s.plant == "ideal" and s.sensing.noise.active:
        raise ScenarioError(
            "sensing.noise", "is applied by the MuJoCo plant only; allowed with plant: ideal: zeros"
        )
    _events(s)
    if s.integrator.backend == "compiled" and s.integrator.method != "DOP853":
        raise ScenarioError(
            "integrator.backend",
            f"compiled integrates DOP853 only (method is {s.integrator.method}); "
            "allowed: scipy, or method: DOP853",
        )
    if s.plant == "ideal" and s.robots.torque_limit is not None:
        raise ScenarioError(
            "robots.torque_limit",
            "is applied by the MuJoCo plant only; allowed with plant: ideal: null",
        )
    if s.robots.no_load_speed is not None and (
        s.plant != "mujoco" or s.robots.torque_limit is None
    ):
        raise ScenarioError(
            "robots.no_load_speed",
            "is the speed limit of the MuJoCo plant's motors, whose stall torque is "
            "robots.torque_limit; allowed: null, or with plant: mujoco and a torque_limit",
        )
    if s.controller.creep_adaptation is not None and s.plant != "mujoco":
        raise ScenarioError(
            "controller.creep_adaptation",
            "estimates the wheel creep of the MuJoCo plant (the ideal plant has none); "
            "allowed with plant: ideal: null",
        )
    if s.expect is not None and s.expect.after >= s.duration:
        raise ScenarioError(
            "expect.after", f"got {s.expect.after:g}; allowed: < duration ({s.duration:g})"
        )
    if s.expect is not None and not any(
        v is not None
        for v in (
            s.expect.formation_error_below,
            s.expect.centroid_error_below,
            s.expect.heading_error_below,
        )
    ):
        raise ScenarioError(
            "expect",
            "names no bound; allowed: formation_error_below, "
            "centroid_error_below, heading_error_below",
        )

    if s.trajectory.type in ("circle", "figure8") and s.trajectory.rate == 0:
        raise ScenarioError(
            "trajectory.rate",
            f"got 0; allowed: a nonzero rate [rad/s] (a {s.trajectory.type} at rate 0 stands still)",
        )
    trajectory = make_trajectory(s.trajectory)
    try:
        check_assumption2(trajectory, s.duration)
    except AssumptionError as exc:
        raise ScenarioError(f"trajectory ({s.trajectory.type})", str(exc)) from None
    if s.controller.command_limits is not None:
        _check_command_limits(s, trajectory)


def _check_command_limits(s: Scenario, trajectory: Trajectory) -> None:
    """Refuse command limits whose knee the reference itself crosses: there the soft limit
    changes nu_d even at zero error, so the formation could never sit on the reference."""
    limits = s.controller.command_limits
    assert limits is not None
    jet = trajectory.jet(check_times(trajectory, s.duration))
    for key, need, unit, what in (
        ("speed", np.abs(jet.speed).max(), "m/s", "speed |v_d|"),
        ("rate", np.abs(jet.w1).max(), "rad/s", "turn rate |w1|"),
    ):
        bound = getattr(limits, key)
        if need > KNEE * bound:
            raise ScenarioError(
                f"controller.command_limits.{key}",
                f"got {bound:g}; the reference's {what} reaches {need:.3g} {unit}, allowed: "
                f">= {need / KNEE:.3g} (the limit is the identity only below {KNEE:g} of it; "
                f"above, it would bend the reference itself and leave a steady tracking error)",
            )
