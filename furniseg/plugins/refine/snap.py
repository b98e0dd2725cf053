"""``refine=snap``: each side of a selected box moved onto the innermost strong edge near it.

The proposals' sides lie on detected lines, and a gap between two fronts shows as an edge on
each side of it (the two fronts' faces end there) with the line often found between them or
on the outer one: the selected boxes come out a pixel or two larger than the elements, which
is what a robot's corners in metres inherit (docs/robot.md). Each side is read across: the
grey image's gradient across the side (|d/dx| for a vertical side, |d/dy| for a horizontal
one, σ = 1 px smoothing, over its 95th percentile, unclipped so a peak keeps its shape),
averaged over the side's middle 80 %, at every whole-pixel position within ``reach`` times
the box's size (at least 2 px, at most ``max_px``) either side. Of the local maxima at least
half the strongest, the side goes to the one farthest inside the box, placed to a fraction of
a pixel (a parabola through the peak and its neighbours). A side with no edge above
``min_edge`` stays where it is.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from furniseg.core.interfaces import BoxRefiner
from furniseg.core.registry import REFINE
from furniseg.core.types import Front
from furniseg.ops.images import smoothed, soft_gradients


def edge_gradients(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|d/dx|, |d/dy| of a grey image as the objectness cues read them, not clipped."""
    return soft_gradients(smoothed(gray), clip=False)


def snap_sides(
    boxes: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    reach: float = 0.08,
    max_px: int = 12,
    min_edge: float = 0.1,
) -> np.ndarray:
    """The boxes (N, 4 xyxy, pixel-edge coordinates) with each side moved to the innermost
    strong edge near it (module docstring), kept inside the image and at least 1 px wide."""
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    gx = np.ascontiguousarray(gx, dtype=np.float32)
    gy = np.ascontiguousarray(gy, dtype=np.float32)
    out = _snap(boxes, gx, gy, float(reach), int(max_px), float(min_edge))
    h, w = gx.shape
    out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0.0, float(w))
    out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0.0, float(h))
    # a side that crossed its opposite one (a box thinner than its edges' reach) stays put
    bad = (out[:, 2] - out[:, 0] < 1.0) | (out[:, 3] - out[:, 1] < 1.0)
    out[bad] = boxes[bad]
    return out


@njit(cache=True)
def _snap(
    boxes: np.ndarray, gx: np.ndarray, gy: np.ndarray, reach: float, max_px: int, min_edge: float
) -> np.ndarray:
    h, w = gx.shape
    out = boxes.copy()
    for b in range(boxes.shape[0]):
        x0, y0, x1, y1 = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3]
        bw, bh = x1 - x0, y1 - y0
        # a side is read over the middle 80 % of its length
        ya, yb = max(int(np.round(y0 + 0.1 * bh)), 0), int(np.round(y1 - 0.1 * bh))
        xa, xb = max(int(np.round(x0 + 0.1 * bw)), 0), int(np.round(x1 - 0.1 * bw))
        yb, xb = min(max(yb, ya + 1), h), min(max(xb, xa + 1), w)
        ya, xa = min(ya, yb - 1), min(xa, xb - 1)
        for k in range(4):
            vertical = k % 2 == 0
            pos = boxes[b, k]
            size = bw if vertical else bh
            r = int(min(max_px, max(2.0, reach * size)))
            base = int(np.round(pos))
            n = w if vertical else h
            # the mean gradient across the side at each position base - r .. base + r (a
            # vertical side reads |d/dx| down its rows ya..yb, a horizontal one |d/dy|)
            prof = np.zeros(2 * r + 1)
            for i in range(2 * r + 1):
                p = base - r + i
                if p < 0 or p >= n:
                    continue
                acc = 0.0
                if vertical:
                    for y in range(ya, yb):
                        acc += gx[y, p]
                    prof[i] = acc / (yb - ya)
                else:
                    for x in range(xa, xb):
                        acc += gy[p, x]
                    prof[i] = acc / (xb - xa)
            top = prof.max()
            if top < min_edge:
                continue
            # of the local maxima at least half the strongest, the one farthest inside
            best = -1
            for i in range(2 * r + 1):
                left = i == 0 or prof[i] >= prof[i - 1]
                right = i == 2 * r or prof[i] >= prof[i + 1]
                if left and right and prof[i] >= 0.5 * top:
                    if k < 2 or best < 0:  # a left / top side: the last; right / bottom: the first
                        best = i
            i = best
            # to a fraction of a pixel: a step between two pixels gives two equal values and
            # the side lies between them; then from the pixel's centre to pixel-edge units
            frac = 0.0
            if 0 < i < 2 * r:
                a, c, e = prof[i - 1], prof[i], prof[i + 1]
                den = a - 2.0 * c + e
                if den < -1e-12:
                    frac = 0.5 * (a - e) / den
            out[b, k] = base - r + i + frac + 0.5
    return out


@REFINE.register("snap")
class SnapSides(BoxRefiner):
    def __init__(self, reach: float = 0.08, max_px: int = 12, min_edge: float = 0.1) -> None:
        self.reach = reach
        self.max_px = max_px
        self.min_edge = min_edge

    def refine(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> np.ndarray:
        if len(boxes) == 0:
            return boxes
        gx, gy = edge_gradients(front.gray)
        return snap_sides(boxes, gx, gy, self.reach, self.max_px, self.min_edge)
