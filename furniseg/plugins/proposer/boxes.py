"""Box arithmetic for proposal pools: IoU, greedy clustering, novelty against a pool."""

from __future__ import annotations

import numpy as np

_CELLS = 1 << 21  # IoU entries per block: bounds the temporaries at a few x 16 MB


def _block(n: int) -> int:
    return max(1, _CELLS // max(n, 1))


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box of ``a`` (n, 4) with every box of ``b`` (m, 4) -> (n, m)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)


def max_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each box of ``a``, its largest IoU with any box of ``b`` (0 if ``b`` is empty)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    out = np.zeros(len(a))
    if len(a) == 0 or len(b) == 0:
        return out
    blk = _block(len(b))
    for s in range(0, len(a), blk):
        out[s : s + blk] = iou_matrix(a[s : s + blk], b).max(axis=1)
    return out


def cluster_unique(boxes: np.ndarray, thr: float) -> np.ndarray:
    """Indices of cluster representatives: walk the boxes in the given order and keep a
    box unless its IoU with an already kept one exceeds ``thr`` (paper: IoU > 0.95 -> one
    representative per cluster). The caller orders boxes best first."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(boxes)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # neighbour lists of the (sparse) "too similar" graph, then one greedy pass
    nbrs: list[np.ndarray] = [np.zeros(0, np.int64)] * n
    blk = _block(n)
    for s in range(0, n, blk):
        sim = iou_matrix(boxes[s : s + blk], boxes) > thr
        rows, cols = np.nonzero(sim)
        if rows.size == 0:
            continue
        split = np.searchsorted(rows, np.arange(1, sim.shape[0]))
        for r, c in enumerate(np.split(cols, split)):
            nbrs[s + r] = c[c < s + r]  # only earlier boxes can suppress this one
    kept = np.zeros(n, dtype=bool)
    for i in range(n):
        if not kept[nbrs[i]].any():
            kept[i] = True
    return np.flatnonzero(kept)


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
