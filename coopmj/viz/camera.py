"""Camera placement for the viewer, as plain geometry on (position, look-at) pairs.

Coordinates are the view's: the floor is the plane z = 0 whether or not the view follows
the formation (following shifts the view in x and y only).
"""

from __future__ import annotations

import numpy as np

__all__ = ["above_floor", "initial_view", "recentred"]

MIN_HEIGHT = 0.02  # of the orbit distance: how far above the floor the camera must stay
MIN_HEIGHT_M = 0.01


def initial_view(centre: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """(position, look-at) showing a formation of ``reach`` metres around ``centre`` (2,)
    from the south, 35 degrees above the horizon."""
    d = max(2.5, 3.0 * (reach + 0.5))
    c = np.asarray(centre, dtype=float)
    return np.array([c[0], c[1] - d, 0.7 * d]), np.array([c[0], c[1], 0.1])


def recentred(
    position: np.ndarray, look_at: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The camera moved so that it looks at ``target`` (2,) on the floor plane's level of
    the current look-at, keeping its direction and distance: re-centring on a formation."""
    look_at = np.asarray(look_at, dtype=float)
    new_look = np.array([target[0], target[1], look_at[2]])
    return np.asarray(position, dtype=float) + (new_look - look_at), new_look


def above_floor(position: np.ndarray, look_at: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The camera lifted above the floor, or None when it is there already.

    The look-at point is kept on or above the floor; a camera lower than ``MIN_HEIGHT`` of
    its orbit distance (at least ``MIN_HEIGHT_M``) swings up about the look-at to that
    height, keeping its azimuth and distance, the way an orbit that stops at the floor
    would."""
    p, a = np.asarray(position, dtype=float).copy(), np.asarray(look_at, dtype=float).copy()
    changed = False
    if a[2] < 0.0:  # panned below the floor: lift both
        p[2] -= a[2]
        a[2] = 0.0
        changed = True
    d = float(np.linalg.norm(p - a))
    z_min = max(MIN_HEIGHT * d, MIN_HEIGHT_M)
    if p[2] < z_min:
        rise = z_min - a[2]
        horizontal = p[:2] - a[:2]
        h = float(np.linalg.norm(horizontal))
        if h > 1e-12 and d > abs(rise):
            p[:2] = a[:2] + horizontal / h * np.sqrt(d * d - rise * rise)
        p[2] = z_min
        changed = True
    return (p, a) if changed else None
