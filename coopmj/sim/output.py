"""The run directory: metrics.json, timeseries.npz, figures and the resolved scenario."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import yaml

from ..scenario.build import Setup
from ..scenario.loader import to_mapping
from .figures import write_figures
from .runner import RunResult

__all__ = ["json_safe", "write_run"]


def json_safe(obj):
    """JSON cannot hold NaN or infinity (written as null) nor numpy scalars (made plain)."""
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [json_safe(v) for v in obj]
    return obj


def write_run(out: Path, setup: Setup, result: RunResult) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(to_mapping(setup.scenario), sort_keys=False))
    result.recorder.save(out / "timeseries.npz")
    (out / "metrics.json").write_text(json.dumps(json_safe(result.metrics), indent=2) + "\n")
    write_figures(result.arrays, setup.graph.edges, out, setup.scenario.name)
