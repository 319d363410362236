"""The sweep's tidy table (CSV and Parquet), its summary (JSON, text) and figure (PNG).

Success rate: the fraction of points whose ``expect`` passed, among the points that ran
without error and have an ``expect``. Convergence-time percentiles are over the points that
converged; how many did is given beside them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.json_safe import json_safe
from .execute import replace_atomically
from .spec import Spec

__all__ = ["summarize", "summary_text", "to_frame", "write_figure", "write_summary", "write_table"]

PERCENTILES = (10, 25, 50, 75, 90)
FIRST = ["point", "key"]
LAST = ["error", "finished_at", "worker"]


def _scalar(v: Any) -> Any:
    # CSV and Parquet columns hold scalars: lists and mappings (K, delays, ...) become JSON.
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def to_frame(rows: list[dict], spec: Spec):
    """One row per point, grid order: point, key, the axes, convergence times, metrics."""
    import pandas as pd

    axes = spec.axis_keys
    df = pd.DataFrame([{k: _scalar(v) for k, v in r.items()} for r in rows])
    if df.empty:
        return pd.DataFrame(columns=FIRST + axes + LAST)
    for col in FIRST + axes + LAST:
        if col not in df:
            df[col] = None
    conv = sorted(c for c in df.columns if "convergence_time" in c)
    middle = [c for c in df.columns if c not in set(FIRST + axes + conv + LAST)]
    return df[FIRST + axes + conv + middle + LAST].sort_values("point", ignore_index=True)


def write_table(df, out: Path) -> None:
    replace_atomically(out / "results.csv", lambda p: df.to_csv(p, index=False))
    replace_atomically(out / "results.parquet", lambda p: df.to_parquet(p, index=False))


def _label(level: dict) -> str:
    def one(v):
        if isinstance(v, float):
            return f"{v:g}"
        return v if isinstance(v, str) else json.dumps(v)

    return ", ".join(one(v) for v in level.values())


def _num(x) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _times(rows: list[dict], column: str) -> dict:
    values = [_num(r.get(column)) for r in rows]
    done = np.array([v for v in values if v is not None])
    thresholds = sorted({t for r in rows if (t := _num(r.get(f"{column}_threshold"))) is not None})
    out = {
        "thresholds": thresholds,
        "points": len(rows),
        "converged": int(done.size),
        "converged_fraction": done.size / len(rows) if rows else None,
    }
    out["percentiles_s"] = {
        f"p{q}": float(np.percentile(done, q)) if done.size else None for q in PERCENTILES
    }
    out["max_s"] = float(done.max()) if done.size else None
    return out


def _cell(rows: list[dict]) -> dict:
    judged = [r["expect_passed"] for r in rows if r.get("expect_passed") in (True, False)]
    times = [t for r in rows if (t := _num(r.get("convergence_time"))) is not None]
    return {
        "points": len(rows),
        "success_rate": sum(judged) / len(judged) if judged else None,
        "converged_fraction": len(times) / len(rows) if rows else None,
        "convergence_time_median_s": float(np.median(times)) if times else None,
    }


def summarize(rows: list[dict], spec: Spec) -> dict:
    """Counts, success rate, convergence-time percentiles, and the same per axis value and
    over the grid of the first two dimensions (aggregated over the others)."""
    by_index = {r["point"]: r for r in rows}
    ok = [r for r in rows if not r.get("error")]
    judged = [r["expect_passed"] for r in ok if r.get("expect_passed") in (True, False)]
    summary = {
        "name": spec.name,
        "points": len(spec.points),
        "finished": len(ok),
        "errors": len(rows) - len(ok),
        "missing": len(spec.points) - len(rows),
        "expect": {
            "evaluated": len(judged),
            "passed": int(sum(judged)),
            "success_rate": sum(judged) / len(judged) if judged else None,
        },
        "convergence_time": _times(ok, "convergence_time"),
        "centroid_convergence_time": _times(ok, "centroid_convergence_time"),
    }

    def ok_rows(select) -> list[dict]:
        return [
            r
            for p in spec.points
            if select(p) and (r := by_index.get(p.index)) is not None and not r.get("error")
        ]

    summary["by_dimension"] = {
        " + ".join(keys): [
            {"value": _label(level), **_cell(ok_rows(lambda p, d=d, i=i: p.coords[d] == i))}
            for i, level in enumerate(spec.levels[d])
        ]
        for d, keys in enumerate(spec.dimensions)
    }
    rows_dim, cols_dim = 0, (1 if len(spec.dimensions) > 1 else None)
    grid = [
        [
            _cell(
                ok_rows(
                    lambda p, i=i, j=j: (
                        p.coords[rows_dim] == i and (cols_dim is None or p.coords[cols_dim] == j)
                    )
                )
            )
            for j in range(len(spec.levels[cols_dim]) if cols_dim is not None else 1)
        ]
        for i in range(len(spec.levels[rows_dim]))
    ]
    summary["grid"] = {
        "rows": " + ".join(spec.dimensions[rows_dim]),
        "row_values": [_label(v) for v in spec.levels[rows_dim]],
        "columns": None if cols_dim is None else " + ".join(spec.dimensions[cols_dim]),
        "column_values": None if cols_dim is None else [_label(v) for v in spec.levels[cols_dim]],
        "cells": grid,
    }
    return summary


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _sec(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g} s"


def grid_markdown(summary: dict) -> str:
    """The grid as a markdown table: cells 'success rate (median convergence time)'."""
    g = summary["grid"]
    cols = g["column_values"] or ["all"]
    lines = [
        f"| {g['rows']} \\ {g['columns'] or ''} | " + " | ".join(cols) + " |",
        "|---" * (len(cols) + 1) + "|",
    ]
    for value, cells in zip(g["row_values"], g["cells"], strict=True):
        text = []
        for c in cells:
            rate = c["success_rate"] if c["success_rate"] is not None else c["converged_fraction"]
            text.append(f"{_pct(rate)} ({_sec(c['convergence_time_median_s'])})")
        lines.append(f"| {value} | " + " | ".join(text) + " |")
    return "\n".join(lines)


def summary_text(summary: dict) -> str:
    s = summary
    lines = [
        f"sweep {s['name']}: {s['points']} points, {s['finished']} finished, "
        f"{s['errors']} errors, {s['missing']} not run"
    ]
    e = s["expect"]
    if e["evaluated"]:
        lines.append(
            f"expect passed: {e['passed']} of {e['evaluated']} ({_pct(e['success_rate'])})"
        )
    for key, what in (
        ("convergence_time", "formation error"),
        ("centroid_convergence_time", "centroid error"),
    ):
        c = s[key]
        if not c["thresholds"]:
            continue
        bound = "/".join(f"{t:g}" for t in c["thresholds"])
        p = c["percentiles_s"]
        lines.append(
            f"convergence time ({what} stays < {bound} m): {c['converged']} of {c['points']} "
            f"converged; "
            + ", ".join(f"{k} {_sec(v)}" for k, v in p.items())
            + f", max {_sec(c['max_s'])}"
        )
    measure = "expect success rate" if e["evaluated"] else "converged fraction"
    lines.append(
        f"{measure} (median convergence time) by {s['grid']['rows']} (rows)"
        + (f" and {s['grid']['columns']} (columns):" if s["grid"]["columns"] else ":")
    )
    lines.append(grid_markdown(summary))
    return "\n".join(lines)


def write_summary(summary: dict, out: Path) -> None:
    replace_atomically(
        out / "summary.json",
        lambda p: p.write_text(json.dumps(json_safe(summary), indent=2) + "\n"),
    )


def write_figure(rows: list[dict], summary: dict, out: Path) -> None:
    """Heat map of the success rate over the first two dimensions, and a histogram of the
    convergence times."""
    # The object-oriented API with its own canvas: no pyplot state, no backend switch.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    g = summary["grid"]
    judged = summary["expect"]["evaluated"] > 0
    field = "success_rate" if judged else "converged_fraction"
    rate = np.array([[np.nan if c[field] is None else c[field] for c in r] for r in g["cells"]])
    fig = Figure(figsize=(12, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax, hx = fig.subplots(1, 2, width_ratios=[1.3, 1])
    im = ax.imshow(rate, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto", origin="lower")
    for i, r in enumerate(g["cells"]):
        for j, c in enumerate(r):
            ax.text(
                j,
                i,
                f"{_pct(c[field])}\n{_sec(c['convergence_time_median_s'])}",
                ha="center",
                va="center",
                fontsize=8,
                bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.6, "lw": 0},
            )
    ax.set_yticks(range(len(g["row_values"])), g["row_values"])
    ax.set_ylabel(g["rows"])
    cols = g["column_values"] or ["all"]
    ax.set_xticks(range(len(cols)), cols)
    ax.set_xlabel(g["columns"] or "")
    ax.set_title(
        f"{summary['name']}: {'expect success rate' if judged else 'converged fraction'}"
        " (median convergence time)",
        fontsize=10,
    )
    fig.colorbar(im, ax=ax, shrink=0.8)
    c = summary["convergence_time"]
    times = [
        t for r in rows if not r.get("error") and (t := _num(r.get("convergence_time"))) is not None
    ]
    if times:
        hx.hist(times, bins=min(30, max(5, len(times) // 3)), color="tab:blue")
    never = c["points"] - c["converged"]
    bound = "/".join(f"{t:g}" for t in c["thresholds"]) or "?"
    hx.set_title(
        f"convergence time (formation error < {bound} m); never: {never} of {c['points']}",
        fontsize=10,
    )
    hx.set_xlabel("time [s]")
    hx.set_ylabel("points")
    replace_atomically(out / "summary.png", lambda p: fig.savefig(p, dpi=110, format="png"))
