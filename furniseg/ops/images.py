"""Image operations: thin gap lines (the "ridge" layer of the edge map) and the pixels near
an edge.

Ridges: two doors of the same colour differ in neither colour nor (at a few metres, with
~2 cm depth noise) depth: the only evidence of their border is the 1-3 px gap between them, a
thin line darker (shadow) or brighter (rim) than both sides. A step-edge detector sees
two weak, opposite steps; the grey level's second derivative across the line sees one
strong extremum. :func:`ridge_mask` marks pixels where |d2I/dy2| (horizontal lines) or
|d2I/dx2| (vertical lines) is a local maximum across the line and large against the
image's own robust noise level (median absolute response), so the rule adapts to
contrast and noise instead of using a fixed grey-level threshold.
"""

from __future__ import annotations

import cv2
import numpy as np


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
