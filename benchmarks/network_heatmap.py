"""Heat maps of the network sweep (``scenarios/sweeps/network.yaml``): one panel per jitter,
packet loss down the rows, delay across the columns, each cell coloured by whether the
point's ``expect`` passed and labelled with the two errors ``expect`` checks, formation (f)
and centroid (c), each the largest over the ``expect`` window (t >= ``expect.after``).
Usage::

    python benchmarks/network_heatmap.py runs/sweeps/network --out docs/network.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

LOSS, DELAY, JITTER = "graph.packet_loss", "graph.delays", "graph.jitter"
FORMATION, CENTROID = "expect_formation_error_max_after", "expect_centroid_error_max_after"


def panels(df: pd.DataFrame) -> list[tuple[float, np.ndarray, np.ndarray, list, list]]:
    """Per jitter value: (jitter, passed grid, (formation, centroid) error grids [m] over the
    ``expect`` window, losses, delays)."""
    out = []
    losses, delays = sorted(df[LOSS].unique()), sorted(df[DELAY].unique())
    for jitter, part in df.groupby(JITTER, sort=True):
        passed = np.full((len(losses), len(delays)), np.nan)
        error = np.full(passed.shape + (2,), np.nan)
        for _, row in part.iterrows():
            i, j = losses.index(row[LOSS]), delays.index(row[DELAY])
            passed[i, j] = float(row["expect_passed"] == True)  # noqa: E712
            error[i, j] = row[FORMATION], row[CENTROID]
        out.append((float(jitter), passed, error, losses, delays))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path, help="the sweep's output directory")
    parser.add_argument("--out", type=Path, default=Path("docs/network.png"))
    args = parser.parse_args()
    df = pd.read_csv(args.sweep / "results.csv")
    found = panels(df)
    fig, axes = plt.subplots(
        1, len(found), figsize=(4.2 * len(found), 4.2), constrained_layout=True, squeeze=False
    )
    for ax, (jitter, passed, error, losses, delays) in zip(axes[0], found, strict=True):
        ax.imshow(passed, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        for i in range(passed.shape[0]):
            for j in range(passed.shape[1]):
                f, c = error[i, j]
                text = "-" if not np.isfinite(f + c) else f"f {100 * f:.1f}\nc {100 * c:.1f}"
                ax.text(j, i, text, ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(delays)), [f"{1000 * d:g}" for d in delays])
        ax.set_yticks(range(len(losses)), [f"{100 * p:g} %" for p in losses])
        ax.set_xlabel("delay [ms]")
        ax.set_ylabel("packet loss")
        rate = np.nanmean(passed)
        ax.set_title(f"jitter up to {1000 * jitter:g} ms: {100 * rate:.0f} % pass", fontsize=10)
    fig.suptitle(
        "expect passed (green) or not (red); labels: largest formation (f) and centroid (c) "
        "error over the expect window [cm]",
        fontsize=10,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
