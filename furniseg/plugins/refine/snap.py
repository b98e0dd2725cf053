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

from furniseg.core.interfaces import BoxRefiner
from furniseg.core.registry import REFINE
from furniseg.core.types import Front
from furniseg.plugins.objectness.cues import smoothed, soft_gradients


def edge_gradients(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|d/dx|, |d/dy| of a grey image as the objectness cues read them, not clipped."""
    return soft_gradients(smoothed(gray), clip=False)


def snap_sides(
    boxes: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    reach: float = 0.05,
    max_px: int = 8,
    min_edge: float = 0.1,
) -> np.ndarray:
    """The boxes (N, 4 xyxy, pixel-edge coordinates) with each side moved to the innermost
    strong edge near it (module docstring), kept inside the image and at least 1 px wide."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    h, w = gx.shape
    cols = np.zeros((h + 1, w))
    cols[1:] = np.cumsum(gx, axis=0)  # a vertical side reads |d/dx| down a column
    rows = np.zeros((h, w + 1))
    rows[:, 1:] = np.cumsum(gy, axis=1)
    out = boxes.copy()
    for b, (x0, y0, x1, y1) in enumerate(boxes):
        bw, bh = x1 - x0, y1 - y0
        ya, yb = max(int(round(y0 + 0.1 * bh)), 0), int(round(y1 - 0.1 * bh))
        xa, xb = max(int(round(x0 + 0.1 * bw)), 0), int(round(x1 - 0.1 * bw))
        yb, xb = min(max(yb, ya + 1), h), min(max(xb, xa + 1), w)
        ya, xa = min(ya, yb - 1), min(xa, xb - 1)
        for k, (pos, size) in enumerate(((x0, bw), (y0, bh), (x1, bw), (y1, bh))):
            vertical = k % 2 == 0
            r = int(min(max_px, max(2, reach * size)))
            base = int(round(pos))
            at = np.arange(base - r, base + r + 1)
            inside = (at >= 0) & (at < (w if vertical else h))
            prof = np.zeros(2 * r + 1)
            p = at[inside]
            if vertical:
                prof[inside] = (cols[yb, p] - cols[ya, p]) / (yb - ya)
            else:
                prof[inside] = (rows[p, xb] - rows[p, xa]) / (xb - xa)
            top = prof.max()
            if top < min_edge:
                continue
            up = np.r_[True, prof[1:] >= prof[:-1]] & np.r_[prof[:-1] >= prof[1:], True]
            peaks = np.flatnonzero(up & (prof >= 0.5 * top))
            i = peaks.max() if k < 2 else peaks.min()  # inside: right of a left side, ...
            # to a fraction of a pixel: a step between two pixels gives two equal values and
            # the side lies between them; then from the pixel's centre to pixel-edge units
            frac = 0.0
            if 0 < i < 2 * r:
                a, c, e = prof[i - 1], prof[i], prof[i + 1]
                den = a - 2.0 * c + e
                frac = 0.5 * (a - e) / den if den < -1e-12 else 0.0
            out[b, k] = base - r + i + frac + 0.5
    out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0.0, float(w))
    out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0.0, float(h))
    # a side that crossed its opposite one (a box thinner than its edges' reach) stays put
    bad = (out[:, 2] - out[:, 0] < 1.0) | (out[:, 3] - out[:, 1] < 1.0)
    out[bad] = boxes[bad]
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
