"""Repeated-size completion: the missing twin of a found element.

Modular furniture repeats its modules: drawers of one stack share a height, doors of one
row a width. When the border between two equal elements shows no line (two same-coloured
drawers with a faint gap), the element on the far side of that border is missed although
its own other sides are found. Translating every found rectangle by its own height (up,
down) and width (left, right), up to ``steps`` times, proposes exactly those twins. A twin
is kept only when its two sides along the shift lie near edge evidence for at least
``min_support`` of their length (the stack's or row's sides go on), and its far side for
at least ``min_far``: that side is often the very border without a line, so it is asked
for less; the near side is the original's and needs no test.
"""

from __future__ import annotations

import numpy as np


def side_support(
    boxes: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]
) -> np.ndarray:
    """Near-edge share of the top, bottom, left and right side of each box -> (n, 4).
    ``rows``/``cols`` are cumulative sums of the near-edge mask along rows (h, w+1) and
    columns (w, h+1)."""
    h, w = shape
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    c0 = np.clip(np.floor(b[:, 0]).astype(np.int64), 0, w - 1)
    c1 = np.clip(np.ceil(b[:, 2]).astype(np.int64), c0 + 1, w)
    r0 = np.clip(np.floor(b[:, 1]).astype(np.int64), 0, h - 1)
    r1 = np.clip(np.ceil(b[:, 3]).astype(np.int64), r0 + 1, h)
    width = (c1 - c0).astype(np.float64)
    height = (r1 - r0).astype(np.float64)
    top = (rows[r0, c1] - rows[r0, c0]) / width
    bot = (rows[r1 - 1, c1] - rows[r1 - 1, c0]) / width
    left = (cols[c0, r1] - cols[c0, r0]) / height
    right = (cols[c1 - 1, r1] - cols[c1 - 1, r0]) / height
    return np.stack([top, bot, left, right], axis=1)


def repeat_boxes(
    boxes: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    shape: tuple[int, int],
    steps: int,
    min_support: float,
    min_far: float = 0.0,
    overshoot: float = 2.0,
) -> np.ndarray:
    """Copies of ``boxes`` shifted by k = 1..``steps`` of their own height or width in
    each direction, inside the front (up to ``overshoot`` px out is clipped back: the
    last module often ends on the front's border), with the side support of the module
    doc. Order: one step before two, so a cap keeps the nearest twins."""
    h, w = shape
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) == 0 or steps <= 0:
        return np.zeros((0, 4))
    bw = (b[:, 2] - b[:, 0])[:, None]
    bh = (b[:, 3] - b[:, 1])[:, None]
    zero = np.zeros_like(bw)
    out, along, far = [], [], []
    # (shift, sides along it, far side) with sides indexed top 0, bottom 1, left 2, right 3
    moves = (((zero, bh), (2, 3), 1), ((zero, -bh), (2, 3), 0))
    moves += (((bw, zero), (0, 1), 3), ((-bw, zero), (0, 1), 2))
    for k in range(1, steps + 1):
        for (dx, dy), sides, f in moves:
            out.append(b + k * np.hstack([dx, dy, dx, dy]))
            along.append(np.tile(sides, (len(b), 1)))
            far.append(np.full(len(b), f))
    cand, along_i, far_i = np.concatenate(out), np.concatenate(along), np.concatenate(far)
    inside = (
        (cand[:, 0] >= -overshoot)
        & (cand[:, 1] >= -overshoot)
        & (cand[:, 2] <= w + overshoot)
        & (cand[:, 3] <= h + overshoot)
    )
    cand, along_i, far_i = cand[inside], along_i[inside], far_i[inside]
    cand[:, [0, 2]] = np.clip(cand[:, [0, 2]], 0, w)
    cand[:, [1, 3]] = np.clip(cand[:, [1, 3]], 0, h)
    if len(cand) == 0:
        return cand
    sup = side_support(cand, rows, cols, shape)
    idx = np.arange(len(cand))
    ok = np.take_along_axis(sup, along_i, axis=1).min(axis=1) >= min_support - 1e-9
    ok &= sup[idx, far_i] >= min_far - 1e-9
    return cand[ok]
