"""Small array helpers for the hot path (the laws run every control step)."""

from __future__ import annotations

import numpy as np


def stack_last(*components: np.ndarray) -> np.ndarray:
    """``np.stack(components, axis=-1)`` for same-shaped inputs, several times cheaper for
    the one-row-per-robot arrays of the control loop (np.stack costs ~5 us per call)."""
    a = np.array(components)
    return a.T if a.ndim <= 2 else np.moveaxis(a, 0, -1)
