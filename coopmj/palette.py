"""One colour per robot, the same in every picture of a run: the viewer's and the video's
decks, slots and trails, and the figures' curves and legends.

Pure numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["palette"]

# Tableau-like colours: distinct on the dark floor and in the uPlot legend.
_COLOURS = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [188, 189, 34],
        [23, 190, 207],
        [127, 127, 127],
    ],
    dtype=np.uint8,
)


def palette(m: int) -> np.ndarray:
    """(m, 3) uint8 colour of each robot: the ten above for up to ten robots, else m hues
    evenly spaced around the colour wheel, so that every robot (and its legend entry) has
    a colour of its own."""
    if m <= len(_COLOURS):
        return _COLOURS[:m].copy()
    import colorsys

    # Alternating lightness separates neighbouring hues, which are close when m is large.
    rgb = [colorsys.hls_to_rgb(j / m, 0.42 if j % 2 else 0.55, 0.75) for j in range(m)]
    return np.round(np.array(rgb) * 255).astype(np.uint8)
