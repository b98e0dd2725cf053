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


def gradient_channels(gray: np.ndarray, channels: str) -> list[np.ndarray]:
    """``magnitude``: the paper's single gradient-magnitude channel; ``oriented``: |∂x| and
    |∂y| apart, so a vertical door bar and a horizontal drawer bar no longer look alike."""
    if channels == "magnitude":
        return [gradient_magnitude(gray)]
    g = gray.astype(np.float32)
    return [
        np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)),
        np.abs(cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)),
    ]


def _pyramid(img: np.ndarray, levels: int) -> list[np.ndarray]:
    """Halving pyramid by 2×2 area averaging, so a cell mean on level k is (up to the
    rounding of box edges to 2^k pixels) the cell mean on the full image."""
    pyr = [img.astype(np.float32)]
    for _ in range(levels):
        h, w = pyr[-1].shape[:2]
        if min(h, w) < 4:
            break
        pyr.append(cv2.resize(pyr[-1], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    return pyr


def resample_boxes(img: np.ndarray, boxes: np.ndarray, m: int, c: int = 1) -> np.ndarray:
    """Area-averaged (N, m, m[, c]) resampling of ``img`` (h, w[, c]) over each box.

    One OpenCV ``INTER_AREA`` call per box, on the pyramid level where the box's shorter
    side still has at least ``m`` pixels: the cost per box is then O(m²)-ish instead of
    O(box area) (4–6× faster for 1,500 proposals than cropping the full-resolution image,
    and faster than an exact vectorised integral-image gather)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = boxes.shape[0]
    out = np.zeros((n, m, m) if c == 1 else (n, m, m, c), dtype=np.float32)
    if n == 0:
        return out
    pyr = _pyramid(img, 6)
    short = np.minimum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    level = np.floor(np.log2(np.maximum(short, 1.0) / m)).astype(np.int64)
    level = np.clip(level, 0, len(pyr) - 1)
    for k in range(len(pyr)):
        idx = np.flatnonzero(level == k)
        if len(idx) == 0:
            continue
        im = pyr[k]
        h, w = im.shape[:2]
        ib = np.round(boxes[idx] / (2**k)).astype(np.int64)
        ib[:, [0, 2]] = np.clip(ib[:, [0, 2]], 0, w)
        ib[:, [1, 3]] = np.clip(ib[:, [1, 3]], 0, h)
        ib[:, 0] = np.minimum(ib[:, 0], w - 1)
        ib[:, 1] = np.minimum(ib[:, 1], h - 1)
        ib[:, 2] = np.maximum(ib[:, 2], ib[:, 0] + 1)
        ib[:, 3] = np.maximum(ib[:, 3], ib[:, 1] + 1)
        for i, (x0, y0, x1, y1) in zip(idx, ib, strict=True):
            out[i] = cv2.resize(im[y0:y1, x0:x1], (m, m), interpolation=cv2.INTER_AREA)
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
    grad: np.ndarray | list[np.ndarray], boxes: np.ndarray, m: int, sigma: float, border: int
) -> np.ndarray:
    """(N, C·m·m) feature vectors f_{r,I} of Eq. 2 for the boxes, from C gradient channels
    (resampled and smoothed apart, scaled to unit RMS together)."""
    chans = grad if isinstance(grad, list) else [grad]
    n = np.asarray(boxes).reshape(-1, 4).shape[0]
    if n == 0:
        return np.zeros((0, len(chans) * m * m))
    if len(chans) > 1:
        stacked = np.stack(chans, axis=-1)  # one resize per box for all channels
        p = resample_boxes(stacked, boxes, m, len(chans))
        p = np.moveaxis(p, -1, 1).reshape(n * len(chans), m, m)
    else:
        p = resample_boxes(chans[0], boxes, m)
    if sigma > 0:  # separable blur of every patch as two large matrix products
        g = _gauss_matrix(m, sigma).astype(np.float32)
        k = len(p)
        p = (p.reshape(k * m, m) @ g.T).reshape(k, m, m)  # along rows of each patch
        p = (g @ p.transpose(1, 0, 2).reshape(m, k * m)).reshape(m, k, m).transpose(1, 0, 2)
        p = np.ascontiguousarray(p)
    if border > 0:
        p[:, :border], p[:, -border:], p[:, :, :border], p[:, :, -border:] = 0, 0, 0, 0
    p = p.reshape(n, -1)
    rms = np.sqrt(np.einsum("nd,nd->n", p, p) / p.shape[1])[:, None]
    return p / np.maximum(rms, 1e-6)
