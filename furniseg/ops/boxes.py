"""Box arithmetic for proposal pools: IoU, greedy clustering, novelty against a pool."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _iou1(a: np.ndarray, b: np.ndarray) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0.0 or ih <= 0.0:
        return 0.0
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0.0 else 0.0


@njit(cache=True)
def _max_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(a.shape[0])
    for i in range(a.shape[0]):
        m = 0.0
        for j in range(b.shape[0]):
            v = _iou1(a[i], b[j])
            if v > m:
                m = v
        out[i] = m
    return out


@njit(cache=True)
def _cluster(boxes: np.ndarray, thr: float, limit: int) -> np.ndarray:
    n = boxes.shape[0]
    kept = np.empty(n, np.int64)
    k = 0
    for i in range(n):
        if k == limit:
            break
        ok = True
        for t in range(k):
            if _iou1(boxes[i], boxes[kept[t]]) > thr:
                ok = False
                break
        if ok:
            kept[k] = i
            k += 1
    return kept[:k]


def max_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each box of ``a``, its largest IoU with any box of ``b`` (0 if ``b`` is empty).
    A compiled double loop: no (n, m) temporaries, which dominated the augmentation's time."""
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 4)
    if len(a) == 0 or len(b) == 0:
        return np.zeros(len(a))
    return _max_iou(a, b)


def cluster_unique(boxes: np.ndarray, thr: float, limit: int = 0) -> np.ndarray:
    """Indices of cluster representatives: walk the boxes in the given order and keep a
    box unless its IoU with an already kept one exceeds ``thr`` (paper: IoU > 0.95 -> one
    representative per cluster). The caller orders boxes best first. ``limit`` > 0 stops
    after that many representatives (the same first ones, without walking the rest)."""
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(boxes) == 0:
        return np.zeros(0, dtype=np.int64)
    return _cluster(boxes, float(thr), int(limit) if limit > 0 else -1)


def add_novel(pool: np.ndarray, new: np.ndarray, thr: float) -> np.ndarray:
    """Boxes of ``new`` (in order) whose IoU with every box of ``pool`` and with every
    earlier accepted new box is <= ``thr`` (paper: 0.85)."""
    new = np.asarray(new, dtype=np.float64).reshape(-1, 4)
    if len(new) == 0:
        return new
    fresh = new[max_iou(new, pool) <= thr]
    if len(fresh) == 0:
        return fresh
    return fresh[cluster_unique(fresh, thr)]


def integral(img: np.ndarray) -> np.ndarray:
    """(H + 1, W + 1) float64 integral image: ``ii[r, c]`` sums ``img[:r, :c]``."""
    ii = np.zeros((img.shape[0] + 1, img.shape[1] + 1), dtype=np.float64)
    np.cumsum(np.cumsum(img, axis=0, dtype=np.float64), axis=1, out=ii[1:, 1:])
    return ii


def box_sums(ii: np.ndarray, r0: np.ndarray, r1: np.ndarray, c0: np.ndarray, c1: np.ndarray):
    """Sums over rows [r0, r1) and columns [c0, c1) of the image behind ``integral`` ``ii``."""
    return ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]
