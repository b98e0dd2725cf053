"""Pieces shared by the edge detectors: multi-scale Canny, depth filling, the front border."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from furniseg.ops.depth import fill_depth
from furniseg.ops.images import percentile


def otsu_threshold(gray: np.ndarray) -> float:
    thr, _ = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(thr)


def canny_multiscale(
    gray: np.ndarray,
    scales: Sequence[float] = (0.75, 1.3),
    sigma: float = 1.0,
    high_max: float = 200.0,
    low_ratio: float = 0.5,
    threshold: str = "otsu_gradient",
) -> np.ndarray:
    """The release's Canny: 5x5 blur, high threshold min(high_max, Otsu), run at several
    scales and OR-ed back at full size (one scale misses either fine or blurred borders).

    ``threshold="otsu_gray"`` is the release's rule (Otsu of the grey levels used as a
    gradient threshold), which finds nothing on a low-contrast front; ``"otsu_gradient"``
    takes Otsu of the gradient magnitudes instead, which follows the image's contrast."""
    h, w = gray.shape
    out = np.zeros((h, w), dtype=bool)
    for s in scales:
        size = (max(8, round(w * s)), max(8, round(h * s)))
        g = cv2.resize(gray, size, interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
        g = cv2.GaussianBlur(g, (5, 5), sigma)
        high = min(high_max, otsu_threshold(g) if threshold == "otsu_gray" else _gradient_otsu(g))
        high = max(high, 10.0)  # a flat image must not turn its noise into edges
        e = cv2.Canny(g, low_ratio * high, high, L2gradient=True)
        if s != 1.0:
            e = cv2.resize(e, (w, h), interpolation=cv2.INTER_NEAREST)
        out |= e > 0
    return out


def _gradient_otsu(g: np.ndarray) -> float:
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.sqrt(gx * gx + gy * gy)
    top = percentile(mag, 99.5)
    if top <= 0:
        return 255.0
    scaled = np.clip(mag / top * 255.0, 0, 255).astype(np.uint8)
    # Canny's thresholds are on the same L2 Sobel magnitude, so map Otsu back to its units
    return otsu_threshold(scaled) / 255.0 * top


def depth_to_gray(depth: np.ndarray) -> np.ndarray:
    """Depth (metres, 0 = missing) as uint8 with missing readings filled, for Canny."""
    d = fill_depth(depth)
    valid = d[d > 0]
    if valid.size == 0:
        return np.zeros(depth.shape, dtype=np.uint8)
    lo, hi = np.percentile(valid, [1, 99])
    span = max(hi - lo, 1e-3)
    return np.clip((d - lo) / span * 255.0, 0, 255).astype(np.uint8)


def add_border(binary: np.ndarray, width: int = 1) -> np.ndarray:
    """The front's outline is always an edge (the release adds a 1-px border)."""
    out = binary.copy()
    if width > 0:
        out[:width, :] = True
        out[-width:, :] = True
        out[:, :width] = True
        out[:, -width:] = True
    return out
