"""The M×M resampled gradient-magnitude patch of each rectangle (paper §3.1.2, "edge profile").

Resampling is area averaging (OpenCV ``INTER_AREA``, one call per box). The patch is then smoothed (Gaussian, σ in patch pixels), its border ring zeroed (every
rectangle has edges on its own border, so they carry no class information), and scaled to
unit root-mean-square so that contrast and lighting changes do not move it.
"""

from __future__ import annotations

import cv2
import numpy as np


def gradient_magnitude(gray: np.ndarray) -> np.ndarray:
    """Sobel gradient magnitude of an 8-bit grey image, float32."""
    g = gray.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    return cv2.magnitude(gx, gy)


def resample_boxes(img: np.ndarray, boxes: np.ndarray, m: int) -> np.ndarray:
    """Area-averaged (N, m, m) resampling of ``img`` over each box (rounded to pixels).

    One OpenCV ``INTER_AREA`` call per box: measured 3–5× faster than an exact vectorised
    integral-image gather for 1,500 boxes, and sub-pixel box edges do not matter here."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = np.zeros((boxes.shape[0], m, m), dtype=np.float32)
    h, w = img.shape[:2]
    ib = np.round(boxes).astype(np.int64)
    ib[:, [0, 2]] = np.clip(ib[:, [0, 2]], 0, w)
    ib[:, [1, 3]] = np.clip(ib[:, [1, 3]], 0, h)
    ib[:, 2] = np.maximum(ib[:, 2], np.minimum(ib[:, 0] + 1, w))
    ib[:, 3] = np.maximum(ib[:, 3], np.minimum(ib[:, 1] + 1, h))
    ib[:, 0] = np.minimum(ib[:, 0], ib[:, 2] - 1)
    ib[:, 1] = np.minimum(ib[:, 1], ib[:, 3] - 1)
    for k, (x0, y0, x1, y1) in enumerate(ib):
        out[k] = cv2.resize(img[y0:y1, x0:x1], (m, m), interpolation=cv2.INTER_AREA)
    return out


def _gauss_matrix(m: int, sigma: float) -> np.ndarray:
    """(m, m) matrix applying a 1-D Gaussian with edge replication (rows sum to 1)."""
    r = int(np.ceil(3 * sigma))
    offs = np.arange(-r, r + 1)
    k = np.exp(-0.5 * (offs / sigma) ** 2)
    k /= k.sum()
    g = np.zeros((m, m))
    for i in range(m):
        np.add.at(g[i], np.clip(i + offs, 0, m - 1), k)
    return g


def gradient_patches(
    grad: np.ndarray, boxes: np.ndarray, m: int, sigma: float, border: int
) -> np.ndarray:
    """(N, m·m) feature vectors f_{r,I} of Eq. 2 for the boxes, from a gradient magnitude."""
    p = resample_boxes(grad, boxes, m)
    if len(p) == 0:
        return np.zeros((0, m * m))
    if sigma > 0:
        g = _gauss_matrix(m, sigma).astype(np.float32)
        p = np.matmul(np.matmul(g, p), g.T)  # separable blur of every patch in two products
    if border > 0:
        p[:, :border], p[:, -border:], p[:, :, :border], p[:, :, -border:] = 0, 0, 0, 0
    p = p.reshape(len(p), -1).astype(np.float64)
    rms = np.sqrt((p * p).mean(axis=1, keepdims=True))
    return p / np.maximum(rms, 1e-6)
