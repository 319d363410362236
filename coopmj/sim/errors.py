"""Formation error, heading spread and centroid error (the goals (22)-(24) of the paper's
section 4).

File formats keep the heading spread under the key ``heading_error`` (time series, metrics
and ``expect.heading_error_below``); it is not a tracking error theta - theta_d."""

from __future__ import annotations

import numpy as np

__all__ = ["centroid_error", "formation_centre", "formation_error", "heading_spread"]


def formation_error(pose: np.ndarray, offsets: np.ndarray) -> float:
    """max over pairs (l, j) of ||(x_l - x_j, y_l - y_j) - (p_l - p_j)||, eq. (22).

    This is the diameter of the points e_j = (x_j, y_j) - p_j, so for many robots only the
    convex hull's vertices are compared (O(m log m) instead of O(m^2))."""
    e = pose[:, :2] - offsets
    if len(e) > 64:
        from scipy.spatial import ConvexHull, QhullError  # (0.2 s to import: only when used)

        try:
            e = e[ConvexHull(e).vertices]
        except QhullError:  # all points (nearly) collinear or coincident: compare them all
            pass
    d = e[:, None, :] - e[None, :, :]
    return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", d, d))))


def heading_spread(pose: np.ndarray) -> float:
    """max over pairs |theta_l - theta_j|, eq. (23), on continuous headings: how far the
    robots' headings are apart, not how far they are from theta_d."""
    return float(pose[:, 2].max() - pose[:, 2].min())


def centroid_error(pose: np.ndarray, reference_xy: np.ndarray) -> float:
    """||mean_j (x_j, y_j) - (x_d, y_d)||, eq. (24)."""
    return float(np.linalg.norm(pose[:, :2].mean(axis=0) - reference_xy))


def formation_centre(
    pose: np.ndarray, offsets: np.ndarray, active: np.ndarray | None = None
) -> np.ndarray:
    """(n, 2) the centroid that eq. (24) compares with the reference, per sample of ``pose``
    (n, m, 3): the robots' mean position or, with ``active`` (n, m) 0/1 (faults), the active
    robots' mean less the mean of their offsets (they keep their slots, so their offsets no
    longer sum to zero)."""
    xy = pose[:, :, :2]
    if active is None:
        return xy.mean(axis=1)
    on = active > 0.5
    count = np.maximum(on.sum(axis=1), 1)[:, None]
    return np.where(on[..., None], xy - offsets, 0.0).sum(axis=1) / count
