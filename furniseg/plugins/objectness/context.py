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
IoU > ``LOCAL`` outscore it. With ``repeats`` also the strongest score among its

* **repeats** -- boxes of the same size (within ``REPEAT_SIZE`` of each side) right beside
  it, aligned with it: directly above or below with the same left and right sides, or
  directly left or right with the same top and bottom, across a gap (or overlap) of at most
  ``REPEAT_GAP`` of its extent that way plus ``REPEAT_GAP_PX``. Modular fronts repeat one
  module: a drawer in a stack of equal drawers has a confident twin beside it even where
  its own seam is too faint to see, while a merge of two drawers has none;

and how many confident (> ``CONFIDENT``) repeats it has (near-duplicates counted each).
All pairs of a 2,000-box pool take a few ms in a compiled loop with no N × N temporaries.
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
REPEAT_SIZE = 0.08
REPEAT_GAP = 0.1
REPEAT_GAP_PX = 3.0
N_REPEAT = 2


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


@njit(cache=True)
def _close(a, b, tol):  # noqa: ANN001, ANN202
    return abs(a - b) <= tol


@njit(cache=True)
def _repeats(boxes, s):  # noqa: ANN001, ANN202
    """Per box, the best score among its repeats and its number of confident repeats."""
    n = boxes.shape[0]
    best = np.zeros(n)
    count = np.zeros(n)
    w = boxes[:, 2] - boxes[:, 0]
    h = boxes[:, 3] - boxes[:, 1]
    for i in range(n):
        tw, th = REPEAT_SIZE * w[i], REPEAT_SIZE * h[i]
        gw = REPEAT_GAP * w[i] + REPEAT_GAP_PX
        gh = REPEAT_GAP * h[i] + REPEAT_GAP_PX
        for j in range(n):
            if i == j or not _close(w[i], w[j], tw) or not _close(h[i], h[j], th):
                continue
            # above / below: the same left and right sides, one's bottom at the other's top
            stacked = (
                _close(boxes[i, 0], boxes[j, 0], tw)
                and _close(boxes[i, 2], boxes[j, 2], tw)
                and (_close(boxes[j, 1], boxes[i, 3], gh) or _close(boxes[i, 1], boxes[j, 3], gh))
            )
            beside = (
                _close(boxes[i, 1], boxes[j, 1], th)
                and _close(boxes[i, 3], boxes[j, 3], th)
                and (_close(boxes[j, 0], boxes[i, 2], gw) or _close(boxes[i, 0], boxes[j, 2], gw))
            )
            if stacked or beside:
                best[i] = max(best[i], s[j])
                if s[j] > CONFIDENT:
                    count[i] += 1.0
    return best, count


def context_cues(boxes: np.ndarray, s: np.ndarray, repeats: bool = False) -> np.ndarray:
    """(N, N_CONTEXT), with ``repeats`` (N, N_CONTEXT + N_REPEAT): own score, best parent,
    child, twin and rival scores, confident children's cover (capped at 2), margin over the
    best parent or child, log(1 + number of local boxes that outscore it); then the best
    repeat's score and log(1 + number of confident repeats)."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    s = np.ascontiguousarray(s, dtype=np.float64).reshape(-1)
    if len(b) != len(s):
        raise ValueError(f"{len(b)} boxes but {len(s)} scores")
    parent, child, twin, rival, cover, above = _relations(b, s)
    out = np.c_[
        s, parent, child, twin, rival, np.minimum(cover, 2.0), s - np.maximum(parent, child),
        np.log1p(above),
    ]  # fmt: skip
    if not repeats:
        return out
    best, count = _repeats(b, s)
    return np.c_[out, best, np.log1p(count)]
