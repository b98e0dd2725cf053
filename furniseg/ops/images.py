"""Image operations: thin gap lines (the "ridge" layer of the edge map), the pixels near an
edge, and the connected components of a map thresholded at fractions of a local peak.

Ridges: two doors of the same colour differ in neither colour nor (at a few metres, with
~2 cm depth noise) depth: the only evidence of their border is the 1-3 px gap between them, a
thin line darker (shadow) or brighter (rim) than both sides. A step-edge detector sees
two weak, opposite steps; the grey level's second derivative across the line sees one
strong extremum. :func:`ridge_mask` marks pixels where |d2I/dy2| (horizontal lines) or
|d2I/dx2| (vertical lines) is a local maximum across the line and large against the
image's own robust noise level (median absolute response), so the rule adapts to
contrast and noise instead of using a fixed grey-level threshold.

Components: :func:`threshold_components` labels the pixels above fractions of a per-pixel
peak (runs of pixels joined row by row in a compiled union-find) and returns each
component's box and area: several times cheaper on sparse maps than thresholding the whole
image and calling ``cv2.connectedComponentsWithStats`` once per fraction (its statistics
pass visits every pixel, background included).

Gradients: :func:`smoothed` and :func:`soft_gradients`, the grey image's |d/dx| and |d/dy|
over their 95th percentiles, as the objectness cues and the refine stage read them.

Percentiles: :func:`percentile` is ``np.percentile(a, q)`` (linear interpolation) to the bit,
from one ``np.partition`` and a minimum over what lies above it: several times cheaper on a
front-sized map, where the per-front maps (gradients, edge and valley scales) take it.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit


def percentile(a: np.ndarray, q: float) -> float:
    """``np.percentile(a, q)`` of all of ``a`` (no NaN), the same value to the bit."""
    flat = np.asarray(a).ravel()
    if flat.size == 0:
        raise ValueError("percentile of an empty array")
    pos = (q / 100.0) * (flat.size - 1)
    lo = int(np.floor(pos))
    hi = min(lo + 1, flat.size - 1)
    part = np.partition(flat, lo)  # one kth: several times faster than [lo, hi]
    a_lo = part[lo]
    a_hi = part[hi:].min() if hi > lo else a_lo  # everything after lo is >= it
    t = pos - lo
    d = a_hi - a_lo
    # numpy's lerp: from the nearer end, so an exact order statistic comes back unrounded
    return float(a_hi - d * (1.0 - t) if t >= 0.5 else a_lo + d * t)


def smoothed(img: np.ndarray) -> np.ndarray:
    """The channel as float32, Gaussian-smoothed (σ = 1 px): the input of every cue map."""
    return cv2.GaussianBlur(np.ascontiguousarray(img, dtype=np.float32), (0, 0), 1.0)


def soft_gradients(g: np.ndarray, clip: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """|∂x|, |∂y| of a ``smoothed`` channel, scaled by their 95th percentiles and (with
    ``clip``) clipped to [0, 1]; unclipped, an edge's peak keeps its shape."""
    out = []
    for dx, dy in ((1, 0), (0, 1)):
        a = np.abs(cv2.Sobel(g, cv2.CV_32F, dx, dy, ksize=3))
        scale = percentile(a, 95)
        if scale <= 1e-9:
            out.append(np.zeros_like(a))
        else:
            out.append(np.clip(a / scale, 0.0, 1.0) if clip else a / scale)
    return out[0], out[1]


def _axis_ridges(d2: np.ndarray, across: int, k: float) -> np.ndarray:
    a = np.abs(d2)
    # robust noise scale: most pixels are flat surface, so the median is the noise floor
    scale = float(np.median(a)) + 1e-6
    prev, nxt = np.roll(a, 1, axis=across), np.roll(a, -1, axis=across)
    return (a >= k * scale) & (a >= prev) & (a >= nxt)


def ridge_mask(gray: np.ndarray, sigma: float = 1.0, k: float = 8.0) -> np.ndarray:
    """Bool (h, w): thin dark or bright axis-parallel lines (see module doc)."""
    g = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), sigma)
    gyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    gxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    # a line across y (horizontal) curves in y, not in x: require the across-curvature to
    # dominate so that blobs and corners (curved both ways) are not lines
    horiz = _axis_ridges(gyy, 0, k) & (np.abs(gyy) > 2.0 * np.abs(gxx))
    vert = _axis_ridges(gxx, 1, k) & (np.abs(gxx) > 2.0 * np.abs(gyy))
    return horiz | vert


def near_edge_mask(binary: np.ndarray, rdt: int) -> np.ndarray:
    """Pixels within chessboard distance ``rdt`` of an edge pixel (a (2rdt+1)^2 dilation
    is exactly the chessboard distance transform thresholded at rdt)."""
    if rdt <= 0:
        return binary.astype(bool)
    k = np.ones((2 * rdt + 1, 2 * rdt + 1), np.uint8)
    return cv2.dilate(binary.astype(np.uint8), k) > 0


@njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _union(parent: np.ndarray, a: int, b: int) -> int:
    ra, rb = _find(parent, a), _find(parent, b)
    if ra < rb:
        parent[rb] = ra
        return ra
    parent[ra] = rb
    return rb


@njit(cache=True)
def threshold_components(
    img: np.ndarray, top: np.ndarray, floor: float, fracs: np.ndarray, min_area: int
) -> np.ndarray:
    """The 8-connected components of ``img`` thresholded at fractions of a per-pixel peak:
    for fraction ``fracs[t]``, the pixels with ``img >= max(fracs[t] * top, floor)``
    (``top`` = inf: never).

    Returns (K, 7) int64 rows ``t, left, top, right, bottom (exclusive), area, order`` of
    the components of at least ``min_area`` pixels, ``order`` the raster order of their
    first pixel within fraction ``t`` (OpenCV's label order). Runs of pixels above the cut
    are joined row by row with a union-find over the runs: one scan of the image per
    fraction and a little work per run; no mask or label image is written."""
    h, w = img.shape
    size = h * ((w + 1) // 2 + 1)  # the most runs an image can hold
    ry = np.empty(size, np.int64)
    rs = np.empty(size, np.int64)
    re = np.empty(size, np.int64)
    parent = np.empty(size, np.int64)
    rows = []
    lo = np.float32(floor)
    for t in range(fracs.shape[0]):
        frac = np.float32(fracs[t])  # the cut in single precision, as the maps are
        n = 0
        prev0, prev1 = 0, 0  # the previous row's runs: [prev0, prev1)
        for y in range(h):
            cur0 = n
            x = 0
            while x < w:
                if img[y, x] < max(frac * top[y, x], lo):
                    x += 1
                    continue
                xs = x
                x += 1
                while x < w and img[y, x] >= max(frac * top[y, x], lo):
                    x += 1
                ry[n], rs[n], re[n], parent[n] = y, xs, x, n
                n += 1
            # join each run to the previous row's runs it touches (8-connected: overlapping
            # or meeting at a corner)
            j = prev0
            for i in range(cur0, n):
                while j < prev1 and re[j] < rs[i]:
                    j += 1
                k = j
                while k < prev1 and rs[k] <= re[i]:
                    _union(parent, i, k)
                    k += 1
                if k > j:
                    j = k - 1
            prev0, prev1 = cur0, n
        if n == 0:
            continue
        # stats per root, numbered in the raster order of their first pixel (runs are in
        # raster order, and the union keeps the smaller index as the root)
        st = np.zeros((n, 5), np.int64)
        idx = np.full(n, -1, np.int64)
        m = 0
        for i in range(n):
            root = _find(parent, i)
            j = idx[root]
            if j < 0:
                j = m
                idx[root] = m
                m += 1
                st[j, 0], st[j, 1], st[j, 2], st[j, 3] = rs[i], ry[i], re[i], ry[i]
            st[j, 0] = min(st[j, 0], rs[i])
            st[j, 2] = max(st[j, 2], re[i])
            st[j, 3] = ry[i]
            st[j, 4] += re[i] - rs[i]
        for j in range(m):
            if st[j, 4] >= min_area:
                rows.append((t, st[j, 0], st[j, 1], st[j, 2], st[j, 3] + 1, st[j, 4], j))
    out = np.zeros((len(rows), 7), np.int64)
    for i in range(len(rows)):
        for c in range(7):
            out[i, c] = rows[i][c]
    return out
