"""``augment=split_merge``: the paper's rectangle-set augmentation (§3.1.1).

* Split: inside each large enough rectangle, the horizontal and vertical edge-pixel
  histograms (share of each row / column of the rectangle lying on an edge); every peak
  above ``split_min_fraction`` cuts the rectangle into two, both kept. This recovers
  borders too short for the global line detector (a drawer split inside one column).
* Merge: neighbours of nearly the same height side by side, and of nearly the same width
  stacked, give their union (a double door from two leaves, a drawer pair).
* Repeat (not in the paper; ``augment/repeat.py``): every rectangle shifted by its own
  height or width, kept where the copy's sides are near edges. Modular furniture repeats
  sizes, so the twin of a found drawer beyond a lineless border is proposed.
* A new rectangle enters only if its IoU with every rectangle already in the pool (and
  every rectangle added before it) is <= ``max_iou`` (paper: 0.85).

Lengths are fractions of the front's longer side (the release's pixels / 500), so the
rules do not depend on the front's resolution.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

from furniseg.core.interfaces import Augmenter
from furniseg.core.registry import AUGMENT
from furniseg.core.types import EdgeMap, Front, ProposalPool
from furniseg.ops.boxes import add_novel
from furniseg.ops.images import near_edge_mask, ridge_mask
from furniseg.plugins.augment.repeat import repeat_boxes


def edge_histograms(binary: np.ndarray, tol: int) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative sums of "edge within ``tol`` px across the line" along rows (h, w+1) and
    along columns (w, h+1), so a row or column segment's edge share costs O(1)."""
    b = binary.astype(np.uint8)
    if tol > 0:
        bh = cv2.dilate(b, np.ones((2 * tol + 1, 1), np.uint8))
        bv = cv2.dilate(b, np.ones((1, 2 * tol + 1), np.uint8))
    else:
        bh = bv = b
    h, w = b.shape
    rows = np.zeros((h, w + 1), np.int32)
    rows[:, 1:] = np.cumsum(bh, axis=1)
    cols = np.zeros((w, h + 1), np.int32)
    cols[:, 1:] = np.cumsum(bv.T, axis=1)
    return rows, cols


@njit(cache=True)
def _peaks(hist: np.ndarray, thr: float, radius: int) -> np.ndarray:
    n = hist.size
    cand = np.empty(n, np.int64)
    k = 0
    for i in range(n):
        v = hist[i]
        if v < thr:
            continue
        ok = True
        for j in range(max(0, i - radius), min(n, i + radius + 1)):
            if hist[j] > v:
                ok = False
                break
        if ok:
            cand[k] = i
            k += 1
    # plateaus: keep the first index of each run of equal maxima (consecutive candidates
    # closer than radius + 1 are one peak)
    out = np.empty(k, np.int64)
    m = 0
    for t in range(k):
        if t == 0 or cand[t] - cand[t - 1] > radius:
            out[m] = cand[t]
            m += 1
    return out[:m]


def histogram_peaks(hist: np.ndarray, thr: float, radius: int) -> np.ndarray:
    """Indices of local maxima of ``hist`` (within +-radius) that reach ``thr``.
    Compiled: it runs twice per box of the pool, where numpy's per-call overhead made the
    split the largest cost of the proposal stage."""
    hist = np.ascontiguousarray(hist, dtype=np.float64)
    if hist.size == 0:
        return np.zeros(0, np.int64)
    return _peaks(hist, float(thr), int(radius))


def _pieces(
    lo: float, hi: float, cuts: np.ndarray, min_piece: float, intervals: bool
) -> list[tuple[float, float]]:
    """Pieces of [lo, hi] cut at ``cuts``. ``intervals=False``: both sides of each cut
    (the paper). ``intervals=True``: every span between two cuts (or the ends), so a
    stack of n drawers inside one box yields every drawer, not only the outer ones."""
    f = (cuts - lo) / max(hi - lo, 1e-9)
    cuts = cuts[(f >= min_piece) & (f <= 1 - min_piece)]
    if not intervals:
        return [(lo, float(c)) for c in cuts] + [(float(c), hi) for c in cuts]
    ends = np.concatenate([[lo], np.sort(cuts), [hi]])
    out = []
    for i in range(len(ends)):
        for j in range(i + 1, len(ends)):
            if (i, j) != (0, len(ends) - 1) and ends[j] - ends[i] >= min_piece * (hi - lo):
                out.append((float(ends[i]), float(ends[j])))
    return out


def split_boxes(
    boxes: np.ndarray,
    binary: np.ndarray,
    min_area: float,
    thr: float,
    min_piece: float,
    margin: int,
    tol: int,
    radius: int,
    intervals: bool = False,
) -> np.ndarray:
    """Both pieces of every cut at an edge-histogram peak of every box (see module doc)."""
    h, w = binary.shape
    rows, cols = edge_histograms(binary, tol)
    out: list[list[float]] = []
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    for x0, y0, x1, y1 in boxes[area >= min_area * h * w]:
        c0, c1 = int(np.clip(np.ceil(x0) + margin, 0, w)), int(np.clip(np.floor(x1) - margin, 0, w))
        r0, r1 = int(np.clip(np.ceil(y0) + margin, 0, h)), int(np.clip(np.floor(y1) - margin, 0, h))
        if c1 - c0 < 2 or r1 - r0 < 2:
            continue
        # horizontal cuts: rows r0..r1-1 scored by their share of columns c0..c1-1 on an edge
        hist_r = (rows[r0:r1, c1] - rows[r0:r1, c0]) / float(c1 - c0)
        ys = histogram_peaks(hist_r, thr, radius) + r0 + 0.5
        for a, b in _pieces(y0, y1, ys, min_piece, intervals):
            out.append([x0, a, x1, b])
        hist_c = (cols[c0:c1, r1] - cols[c0:c1, r0]) / float(r1 - r0)
        xs = histogram_peaks(hist_c, thr, radius) + c0 + 0.5
        for a, b in _pieces(x0, x1, xs, min_piece, intervals):
            out.append([a, y0, b, y1])
    return np.array(out, dtype=np.float64).reshape(-1, 4)


def merge_boxes(
    boxes: np.ndarray, size_tol: float, offset_tol: float, max_gap: float
) -> np.ndarray:
    """Unions of neighbours: nearly equal height side by side, nearly equal width stacked.
    ``size_tol``/``offset_tol``/``max_gap`` in pixels; overlaps up to ``max_gap`` too."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros((0, 4))
    out = []
    for ax in (0, 1):  # 0: side by side (compare heights), 1: stacked (compare widths)
        lo, hi = (0, 2) if ax == 0 else (1, 3)  # along the merge direction
        plo, phi = (1, 3) if ax == 0 else (0, 2)  # across it
        size = b[:, phi] - b[:, plo]
        centre = 0.5 * (b[:, phi] + b[:, plo])
        gap = b[None, :, lo] - b[:, None, hi]  # j starts after i ends
        ok = (
            (np.abs(size[:, None] - size[None, :]) <= size_tol)
            & (np.abs(centre[:, None] - centre[None, :]) <= offset_tol)
            & (np.abs(gap) <= max_gap)
            & (b[None, :, hi] > b[:, None, hi])  # j really lies beyond i
        )
        i, j = np.nonzero(ok)
        # most alike first: if a cap cuts the list, the likeliest pairs survive
        cost = np.abs(size[i] - size[j]) + np.abs(centre[i] - centre[j]) + np.abs(gap[i, j])
        order = np.argsort(cost, kind="stable")
        i, j = i[order], j[order]
        if i.size:
            u = np.stack(
                [
                    np.minimum(b[i, 0], b[j, 0]),
                    np.minimum(b[i, 1], b[j, 1]),
                    np.maximum(b[i, 2], b[j, 2]),
                    np.maximum(b[i, 3], b[j, 3]),
                ],
                axis=1,
            )
            out.append(u)
    return np.concatenate(out) if out else np.zeros((0, 4))


@AUGMENT.register("split_merge")
class SplitMerge(Augmenter):
    """Split at edge-histogram peaks and merge similar neighbours (paper §3.1.1)."""

    def __init__(
        self,
        split: bool = True,
        merge: bool = True,
        max_iou: float = 0.85,
        split_min_area: float = 0.01,
        split_min_fraction: float = 0.8,
        split_min_piece: float = 0.1,
        split_margin: int = 4,
        split_tol: int = 1,
        split_peak_radius: int = 3,
        merge_size_tol: float = 0.04,
        merge_offset_tol: float = 0.04,
        merge_max_gap: float = 0.08,
        max_new: int = 500,
        split_intervals: bool = False,
        split_ridge: bool = True,
        ridge_sigma: float = 2.0,
        ridge_k: float = 5.0,
        repeat: bool = True,
        repeat_steps: int = 2,
        repeat_min_support: float = 0.6,
        repeat_min_far: float = 0.0,
        repeat_rdt: int = 3,
        repeat_max_new: int = 300,
    ) -> None:
        self.split = split
        self.merge = merge
        self.max_iou = max_iou
        self.split_min_area = split_min_area
        self.split_min_fraction = split_min_fraction
        self.split_min_piece = split_min_piece
        self.split_margin = split_margin
        self.split_tol = split_tol
        self.split_peak_radius = split_peak_radius
        self.merge_size_tol = merge_size_tol
        self.merge_offset_tol = merge_offset_tol
        self.merge_max_gap = merge_max_gap
        self.max_new = max_new
        self.split_intervals = split_intervals
        self.split_ridge = split_ridge
        self.ridge_sigma = ridge_sigma
        self.ridge_k = ridge_k
        self.repeat = repeat
        self.repeat_steps = repeat_steps
        self.repeat_min_support = repeat_min_support
        self.repeat_min_far = repeat_min_far
        self.repeat_rdt = repeat_rdt
        self.repeat_max_new = repeat_max_new

    def _ridge(self, front: Front | None, edges: EdgeMap) -> np.ndarray | None:
        if "ridge" in edges.layers:
            return edges.layers["ridge"]
        if front is None:
            return None
        return ridge_mask(front.gray, self.ridge_sigma, self.ridge_k)

    def augment(self, front: Front | None, edges: EdgeMap, pool: ProposalPool) -> ProposalPool:
        binary = edges.binary
        h, w = binary.shape
        scale = float(max(h, w))
        base = pool.boxes[: pool.n_initial]
        boxes, origin = pool.boxes, list(pool.origin)
        n_split_merge = 0  # max_new caps split + merge; repeat has a cap of its own
        ridge = self._ridge(front, edges) if self.split_ridge or self.repeat else None
        with_ridge = binary | ridge if ridge is not None else binary
        for step in ("split", "repeat", "merge"):
            if not getattr(self, step):
                continue
            cap = self.max_new
            if step == "split":
                # the gap between two same-coloured IEs is a thin line, not a step: the
                # local search inside a box also counts ridge pixels (ops/images.py)
                new = split_boxes(
                    base,
                    with_ridge if self.split_ridge else binary,
                    self.split_min_area,
                    self.split_min_fraction,
                    self.split_min_piece,
                    self.split_margin,
                    self.split_tol,
                    self.split_peak_radius,
                    self.split_intervals,
                )
            elif step == "repeat":
                rows, cols = edge_histograms(near_edge_mask(with_ridge, self.repeat_rdt), 0)
                # the whole front has no twin inside itself
                whole = ((boxes[:, 2] - boxes[:, 0]) >= w) & ((boxes[:, 3] - boxes[:, 1]) >= h)
                new = repeat_boxes(
                    boxes[~whole],
                    rows,
                    cols,
                    (h, w),
                    self.repeat_steps,
                    self.repeat_min_support,
                    self.repeat_min_far,
                )
                cap = self.repeat_max_new
            else:
                # the whole front merges with nothing; keep it out of the pair search
                parts = base[((base[:, 2] - base[:, 0]) < w) | ((base[:, 3] - base[:, 1]) < h)]
                new = merge_boxes(
                    parts,
                    self.merge_size_tol * scale,
                    self.merge_offset_tol * scale,
                    self.merge_max_gap * scale,
                )
            new = add_novel(boxes, new, self.max_iou)
            if cap > 0:
                new = new[: max(0, cap - (0 if step == "repeat" else n_split_merge))]
            if step != "repeat":
                n_split_merge += len(new)
            boxes = np.concatenate([boxes, new])
            origin += [step] * len(new)
        return ProposalPool(
            boxes=boxes, n_initial=pool.n_initial, origin=np.array(origin, dtype="<U8")
        )
