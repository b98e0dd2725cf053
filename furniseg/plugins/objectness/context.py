"""Relational cues of the second objectness stage: what the rest of the pool says about a box.

A per-box classifier cannot see that a well-bordered fragment lies inside a better-bordered
whole, or that a merge holds two confident elements -- the evidence that decides between
them sits in the *other* proposals. Given every proposal's first-stage score ``s``, each box
gets the strongest score among its

* **parents** -- boxes holding ≥ ``NEST`` of its area that are not the same element
  (IoU ≤ ``SAME``): a fragment has a confident parent;
* **children** -- boxes it holds ≥ ``NEST`` of, not the same element: a merge has
  confident children, and ``children_cover`` is the share of its area they cover;
* **twins** -- boxes with IoU > ``TWIN`` (near-duplicates): of several copies of one
  element, only the best should stay confident;
* **rivals** -- other boxes overlapping > ``RIVAL`` of the smaller area, neither nested nor
  twins (a shifted or crossing alternative);

plus its own score, its margin over the best parent or child, and how many boxes with
IoU > ``LOCAL`` outscore it. All pairs of a 2,000-box pool take a few ms in a compiled loop
with no N × N temporaries.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NEST = 0.85
SAME = 0.65
TWIN = 0.5
RIVAL = 0.15
LOCAL = 0.3
CONFIDENT = 0.5
N_CONTEXT = 8


@njit(cache=True)
def _relations(boxes, s):  # noqa: ANN001, ANN202
    n = boxes.shape[0]
    parent = np.zeros(n)
    child = np.zeros(n)
    twin = np.zeros(n)
    rival = np.zeros(n)
    cover = np.zeros(n)
    above = np.zeros(n)
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            iw = min(boxes[i, 2], boxes[j, 2]) - max(boxes[i, 0], boxes[j, 0])
            ih = min(boxes[i, 3], boxes[j, 3]) - max(boxes[i, 1], boxes[j, 1])
            if iw <= 0.0 or ih <= 0.0:
                continue
            inter = iw * ih
            iou = inter / (area[i] + area[j] - inter)
            if iou > LOCAL and s[j] > s[i]:
                above[i] += 1.0
            if iou > TWIN:
                twin[i] = max(twin[i], s[j])
                continue
            if iou <= SAME and inter >= NEST * area[i]:
                parent[i] = max(parent[i], s[j])
            elif iou <= SAME and inter >= NEST * area[j]:
                child[i] = max(child[i], s[j])
                if s[j] > CONFIDENT:
                    cover[i] += inter / area[i]
            elif inter > RIVAL * min(area[i], area[j]):
                rival[i] = max(rival[i], s[j])
    return parent, child, twin, rival, cover, above


def context_cues(boxes: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(N, N_CONTEXT): own score, best parent, child, twin and rival scores, confident
    children's cover (capped at 2), margin over the best parent or child, log(1 + number of
    local boxes that outscore it)."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    s = np.ascontiguousarray(s, dtype=np.float64).reshape(-1)
    if len(b) != len(s):
        raise ValueError(f"{len(b)} boxes but {len(s)} scores")
    parent, child, twin, rival, cover, above = _relations(b, s)
    return np.c_[
        s, parent, child, twin, rival, np.minimum(cover, 2.0), s - np.maximum(parent, child),
        np.log1p(above),
    ]  # fmt: skip
