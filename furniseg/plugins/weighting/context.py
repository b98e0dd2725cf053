"""Layout context of a rectangle, read from the image (a cue of the shape prior p(r | l), Eq. 1).

A handle-less short wide door and a drawer look alike on their own; their surroundings
do not. Modular furniture repeats its parts: drawers come in stacks of equal width, often
of equal height, doors in pairs of equal height side by side. Whether a rectangle's
neighbours repeat it is read **from straight edges in the grey image itself, never from
the other proposals**: at test time the scored boxes are a pool of ~1,000 proposals, at
oracle time the true rectangles, and a cue computed from the boxes would tell the two
apart (and leak the ground truth into the oracle figures).

Straight-edge maps: |∂y| and |∂x| of the smoothed grey image, each opened along its line
direction (only straight runs several pixels long survive, so texture and handles drop
out), relative to the front's own strong-gradient level (gain and contrast cancel). Per
rectangle, through integral images (1,500 boxes cost a few milliseconds):

* ``own_h``, ``own_v``: edge strength along its top/bottom and left/right sides;
* ``repeat_v``: the strongest horizontal edge one box height (±10 %) above its top or
  below its bottom, over its width — a same-height neighbour in a stack;
* ``repeat_h``: the same one box width left or right — a same-width neighbour in a row;
* ``continue_v``: its left and right sides continue half a height above or below —
  neighbours of the same width; ``continue_h``: top and bottom continue left or right;
* ``inner_h``: straight horizontal structure inside (boards, grip rails);
* position in the front: centre height, distance of the centre from the vertical centre
  line, share of the front above and below the rectangle.

Only the grey image is read, so the cue is the same with depth on and off.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.ops.boxes import box_sums, integral

CONTEXT_FEATURES = (
    "own_h",
    "own_v",
    "repeat_v",
    "repeat_h",
    "continue_v",
    "continue_h",
    "inner_h",
    "centre_y",
    "off_centre_x",
    "above",
    "below",
)


def straight_edge_maps(
    gray: np.ndarray, sigma: float = 1.0, run: float = 0.04
) -> tuple[np.ndarray, np.ndarray]:
    """(horizontal, vertical) straight-edge strength maps, relative to the front's own
    95th-percentile gradient."""
    g = cv2.GaussianBlur(np.asarray(gray, dtype=np.float32), (0, 0), sigma)
    gx = np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3))
    gy = np.abs(cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3))
    n = max(9, int(run * max(g.shape)) | 1)
    eh = cv2.morphologyEx(gy, cv2.MORPH_OPEN, np.ones((1, n), np.uint8))
    ev = cv2.morphologyEx(gx, cv2.MORPH_OPEN, np.ones((n, 1), np.uint8))
    ref = float(np.percentile(np.maximum(gx, gy)[::2, ::2], 95)) + 1e-3
    return eh / ref, ev / ref


def _mean(ii: np.ndarray, r0, r1, c0, c1) -> np.ndarray:
    """Mean over rows [r0, r1) and columns [c0, c1), clipped to the map; 0 if empty."""
    h, w = ii.shape[0] - 1, ii.shape[1] - 1
    r0, r1 = np.clip(r0, 0, h), np.clip(r1, 0, h)
    c0, c1 = np.clip(c0, 0, w), np.clip(c1, 0, w)
    r1, c1 = np.maximum(r1, r0), np.maximum(c1, c0)
    n = (r1 - r0) * (c1 - c0)
    return np.where(n > 0, box_sums(ii, r0, r1, c0, c1) / np.maximum(n, 1), 0.0)


def context_features(
    gray: np.ndarray,
    boxes: np.ndarray,
    band: int = 2,
    offsets: tuple[float, ...] = (0.9, 1.0, 1.1),
) -> np.ndarray:
    """(N, 11) layout context of each box (``CONTEXT_FEATURES``), never NaN."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(b)
    if n == 0:
        return np.zeros((0, len(CONTEXT_FEATURES)))
    eh, ev = straight_edge_maps(gray)
    hh, ww = eh.shape
    ih, iv = integral(eh), integral(ev)
    x0, y0, x1, y1 = (np.round(b[:, i]).astype(int) for i in range(4))
    w, h = np.maximum(x1 - x0, 1), np.maximum(y1 - y0, 1)
    mx, my = (0.1 * w).astype(int), (0.1 * h).astype(int)  # corners belong to both sides

    def hline(y, a, c):  # horizontal edge in a band of rows around y, columns [a, c)
        return _mean(ih, y - band, y + band + 1, a, c)

    def vline(x, a, c):
        return _mean(iv, a, c, x - band, x + band + 1)

    own_h = 0.5 * (hline(y0, x0 + mx, x1 - mx) + hline(y1, x0 + mx, x1 - mx))
    own_v = 0.5 * (vline(x0, y0 + my, y1 - my) + vline(x1, y0 + my, y1 - my))
    rep_v, rep_h = np.zeros(n), np.zeros(n)
    for o in offsets:
        dy, dx = (o * h).astype(int), (o * w).astype(int)
        up = np.where(y0 - dy >= 0, hline(y0 - dy, x0 + mx, x1 - mx), 0.0)
        down = np.where(y1 + dy < hh, hline(y1 + dy, x0 + mx, x1 - mx), 0.0)
        left = np.where(x0 - dx >= 0, vline(x0 - dx, y0 + my, y1 - my), 0.0)
        right = np.where(x1 + dx < ww, vline(x1 + dx, y0 + my, y1 - my), 0.0)
        rep_v = np.maximum(rep_v, np.maximum(up, down))
        rep_h = np.maximum(rep_h, np.maximum(left, right))
    below, above = np.minimum(y1 + h // 2, hh), np.maximum(y0 - h // 2, 0)
    cont_v = 0.5 * np.maximum(
        vline(x0, y1, below) + vline(x1, y1, below), vline(x0, above, y0) + vline(x1, above, y0)
    )
    rightward, leftward = np.minimum(x1 + w // 2, ww), np.maximum(x0 - w // 2, 0)
    cont_h = 0.5 * np.maximum(
        hline(y0, x1, rightward) + hline(y1, x1, rightward),
        hline(y0, leftward, x0) + hline(y1, leftward, x0),
    )
    inner_h = _mean(ih, y0 + my, y1 - my, x0 + mx, x1 - mx)
    edges = np.log1p(
        np.maximum(np.stack([own_h, own_v, rep_v, rep_h, cont_v, cont_h, inner_h], 1), 0)
    )
    cy, cx = (b[:, 1] + b[:, 3]) / (2 * hh), (b[:, 0] + b[:, 2]) / (2 * ww)
    position = np.stack([cy, np.abs(cx - 0.5), b[:, 1] / hh, 1.0 - b[:, 3] / hh], axis=1)
    return np.nan_to_num(np.concatenate([edges, position], axis=1), nan=0.0, posinf=0.0, neginf=0.0)
