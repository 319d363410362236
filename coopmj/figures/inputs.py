"""What the figures draw besides the time series (:class:`FigureInputs`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..scenario.build import Setup

__all__ = ["FigureInputs"]


@dataclass(frozen=True)
class FigureInputs:
    """What the figures draw besides the time series: the scenario's name, formation and
    graph, its ``expect`` bounds, and the plant's limits.

    ``bounds`` maps an error series of :class:`Timeseries` (``formation_error``,
    ``centroid_error``, ``heading_error``) to its ``expect`` bound, checked for
    t >= ``after`` (None without ``expect``).
    """

    name: str
    offsets: np.ndarray  # (m, 2) formation offsets phi_j [m], world frame (22)
    edges: np.ndarray  # (E, 2) robot index pairs of the graph
    after: float | None = None  # [s]
    bounds: Mapping[str, float] = field(default_factory=dict)
    torque_limit: float | None = None  # [N m] per wheel; None: unlimited
    slip_threshold: float | None = None  # [m/s] the MuJoCo plant's traction threshold
    max_age: float | None = None  # [s] graph.max_age: older held messages are not used

    @classmethod
    def of(cls, setup: Setup, metrics: Mapping[str, Any]) -> FigureInputs:
        """The inputs of a run of ``setup`` whose ``metrics.json`` is ``metrics`` (the
        torque limit and slip threshold are the plant's, reported there)."""
        e = setup.scenario.expect
        bounds = {}
        if e is not None:
            for key in ("formation_error", "centroid_error", "heading_error"):
                if (b := getattr(e, f"{key}_below")) is not None:
                    bounds[key] = float(b)
        limit, slip = metrics.get("torque_limit"), metrics.get("wheel_slip_threshold")
        return cls(
            name=setup.scenario.name,
            offsets=np.asarray(setup.offsets, float),
            edges=np.asarray(setup.graph.edges, int).reshape(-1, 2),
            after=None if e is None else float(e.after),
            bounds=bounds,
            torque_limit=None if limit is None else float(limit),
            slip_threshold=None if slip is None else float(slip),
            max_age=setup.scenario.graph.max_age,
        )
