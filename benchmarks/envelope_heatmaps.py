"""Side-by-side heat maps of two operating-envelope sweeps (plain law, robust options).

Reads the ``results.csv`` that ``coopmj sweep`` wrote for ``scenarios/sweeps/envelope.yaml``
and ``envelope_robust.yaml`` and draws, for each, the success rate of ``expect`` over the
seeds: rows are the consensus gain b = mu and the velocity-loop gain K, columns the initial
offset and the actuator / reference case. Usage::

    python benchmarks/envelope_heatmaps.py runs/sweeps/envelope runs/sweeps/envelope-robust \\
        --out docs/envelope.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

ROWS = ["graph.weight", "controller.K"]
COLS = ["robots.initial.position_spread", "robots.torque_limit", "trajectory.radius"]


def success_grid(run_dir: Path) -> tuple[np.ndarray, list[str], list[str], float, int]:
    df = pd.read_csv(run_dir / "results.csv")
    df["row"] = [
        f"b = mu = {w:g}, K = {tuple(json.loads(k))}"
        for w, k in zip(df[ROWS[0]], df[ROWS[1]], strict=True)
    ]
    df["col"] = [
        f"{o:g} m, {lim:g} N m, r {r:g} m"
        for o, lim, r in zip(df[COLS[0]], df[COLS[1]], df[COLS[2]], strict=True)
    ]
    df["passed"] = (df["expect_passed"] == True).astype(float)  # noqa: E712
    rate = df.groupby(["row", "col"], sort=False)["passed"].mean().unstack("col")
    return (
        rate.to_numpy(float),
        list(rate.index),
        list(rate.columns),
        float(df["passed"].mean()),
        len(df),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plain", type=Path)
    parser.add_argument("robust", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/envelope.png"))
    args = parser.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(15, 5.5), constrained_layout=True)
    for ax, (title, run) in zip(
        axes,
        (
            ("the paper's law", args.plain),
            (
                "projection + directional cond. integration + command limits\n"
                "+ creep adaptation, motors speed-limited (60 rad/s)",
                args.robust,
            ),
        ),
        strict=True,
    ):
        grid, rows, cols, total, n = success_grid(run)
        im = ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                ax.text(j, i, f"{100 * grid[i, j]:.0f} %", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right", fontsize=7)
        ax.set_yticks(range(len(rows)), rows, fontsize=8)
        ax.set_xlabel("initial offset, torque limit, reference radius (1 m/s)")
        ax.set_title(f"{title}: {100 * total:.0f} % of {n} points pass", fontsize=10)
    fig.colorbar(im, ax=axes, label="success rate of expect over 3 seeds")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
