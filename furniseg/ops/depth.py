"""Depth operations: missing readings filled, the front plane fitted and taken away, and
RANSAC's vote of many plane hypotheses."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage


@njit(cache=True)
def inlier_counts(
    points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, band: np.ndarray
) -> np.ndarray:
    """(H,) how many of the (N, 3) ``points`` lie within ``band`` ((N,), per point) of each
    plane ``normals[j] . X = offsets[j]``: RANSAC's vote, in one compiled pass per
    hypothesis (no N x H matrix of distances is made)."""
    n_h = normals.shape[0]
    out = np.zeros(n_h, np.int64)
    for j in range(n_h):
        a, b, c, off = normals[j, 0], normals[j, 1], normals[j, 2], offsets[j]
        k = 0
        for i in range(points.shape[0]):
            if abs(points[i, 0] * a + points[i, 1] * b + points[i, 2] * c - off) < band[i]:
                k += 1
        out[j] = k
    return out


def fill_depth(depth: np.ndarray) -> np.ndarray:
    """Replace missing readings (0 or non-finite) by the nearest valid one, so gradients
    do not see fake steps of several metres where the sensor lost the surface."""
    d = np.asarray(depth, dtype=np.float32)
    missing = ~np.isfinite(d) | (d <= 0)
    if not missing.any():
        return d
    if missing.all():
        return np.zeros_like(d)
    idx = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
    return d[idx[0], idx[1]]


def front_plane_residual(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth (mm) minus the robustly fitted front plane, missing readings filled; and the
    missing mask. The plane absorbs the viewing angle so only relief remains."""
    d = np.asarray(depth, dtype=np.float32)
    missing = ~np.isfinite(d) | (d <= 0)
    filled = fill_depth(d) * 1000.0
    h, w = d.shape
    valid = np.flatnonzero(~missing.ravel())
    if valid.size < 10:
        return np.zeros_like(filled), missing
    rng = np.random.default_rng(0)
    idx = valid if valid.size <= 20000 else rng.choice(valid, 20000, replace=False)
    ys, xs = np.divmod(idx, w)
    z = filled.ravel()[idx]
    A = np.stack([xs, ys, np.ones_like(xs)], axis=1).astype(np.float64)
    # start from the median plane and refit on the inliers: recessed shelves and
    # protruding handles must not tilt the plane (plain least squares would)
    coef = np.array([0.0, 0.0, float(np.median(z))])
    for _ in range(4):
        res = np.abs(z - A @ coef)
        keep = res <= max(3.0 * float(np.median(res)), 5.0)
        if keep.sum() < 3:
            break
        coef, *_ = np.linalg.lstsq(A[keep], z[keep], rcond=None)
    yy, xx = np.mgrid[0:h, 0:w]
    plane = coef[0] * xx + coef[1] * yy + coef[2]
    return (filled - plane).astype(np.float32), missing
