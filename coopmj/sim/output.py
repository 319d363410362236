"""The run directory: metrics.json, timeseries.npz, figures and the resolved scenario."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from ..scenario.build import Setup
from ..scenario.loader import to_mapping
from .figures import write_figures
from .json_safe import json_safe
from .runner import RunResult

__all__ = ["write_run"]


def write_run(out: Path, setup: Setup, result: RunResult) -> None:
    """Write a run directory.

    Parameters
    ----------
    out
        The directory (created if missing): ``scenario.yaml`` (every default filled in),
        ``timeseries.npz``, ``metrics.json`` and the figures.
    setup
        The built scenario that was run.
    result
        What :func:`coopmj.sim.runner.simulate` returned (also for a run that diverged).
    """
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(to_mapping(setup.scenario), sort_keys=False))
    result.timeseries.save(out / "timeseries.npz")
    (out / "metrics.json").write_text(json.dumps(json_safe(result.metrics), indent=2) + "\n")
    write_figures(result.timeseries, setup.graph.edges, out, setup.scenario.name)
