"""Pinned metrics of the shipped scenarios: what a refactor must leave unchanged.

``tests/pinned_metrics.json`` holds, for every shipped scenario, the metrics that describe
its behaviour (errors, Lyapunov values, torques, estimates). :mod:`test_shipped_scenarios`
compares each run against it. A change that is meant to alter behaviour regenerates the
file, and its commit says why::

    python -m tests.pins          # rewrite tests/pinned_metrics.json from the current code
    python -m tests.pins a b      # only the pins of scenarios/a.yaml and b.yaml
"""

from __future__ import annotations

import json
import math
from pathlib import Path

PINS = Path(__file__).with_name("pinned_metrics.json")

KEYS = (
    "formation_error_initial",
    "formation_error_final",
    "formation_error_tail_max",
    "centroid_error_final",
    "centroid_error_tail_max",
    "heading_error_final",
    "lyapunov_initial",
    "lyapunov_final",
    "torque_peak",
    "torque_saturation_fraction",
    "torque_saturation_fraction_wheels",
    "wheel_slip_peak",
    "traction_exceeded_fraction",
    # the network model's (only in runs that have one)
    "network_message_loss_fraction",
    "network_message_age_mean",
    "network_link_uptime_fraction",
    "robots_active_final",
)
PER_ROBOT = ("mass_effective", "inertia_effective", "mass_estimate_final", "inertia_estimate_final")

RTOL = 1e-6
"""Relative tolerance: "unchanged to rounding". A refactor that reorders floating-point
operations moves these by ~1e-12; a change of behaviour moves them by far more."""


def pinned_view(metrics: dict) -> dict:
    """The pinned part of a run's metrics."""
    view = {k: metrics[k] for k in KEYS if k in metrics}
    view.update({k: metrics["per_robot"][k] for k in PER_ROBOT})
    return view


def mismatches(actual: dict, expected: dict) -> list[str]:
    """Keys whose values differ beyond :data:`RTOL` (or are missing on one side)."""
    bad = []
    for key in sorted(set(actual) | set(expected)):
        a, e = actual.get(key), expected.get(key)
        if a is None or e is None:
            if a != e:
                bad.append(f"{key}: {a!r} != pinned {e!r}")
            continue
        pairs = zip(a, e, strict=True) if isinstance(e, list) else [(a, e)]
        if any(not math.isclose(x, y, rel_tol=RTOL, abs_tol=1e-12) for x, y in pairs):
            bad.append(f"{key}: {a!r} != pinned {e!r}")
    return bad


def _regenerate(only: list[str]) -> None:
    """Rewrite the pins of every shipped scenario, or of the stems ``only`` names (the
    others' pins are kept as they are)."""
    from coopmj.scenario import build, load_scenario
    from coopmj.sim.runner import simulate

    root = Path(__file__).resolve().parents[1] / "scenarios"
    pins = json.loads(PINS.read_text()) if only else {}
    for path in sorted(root.glob("*.yaml")):
        if only and path.stem not in only:
            continue
        metrics = simulate(build(load_scenario(path)), progress=False).metrics
        pins[path.stem] = pinned_view(metrics)
        print(path.stem, pins[path.stem]["formation_error_final"], flush=True)
    PINS.write_text(json.dumps(dict(sorted(pins.items())), indent=1) + "\n")
    print(f"wrote {PINS}")


if __name__ == "__main__":
    import sys

    _regenerate(sys.argv[1:])
