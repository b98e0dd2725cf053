"""Per-box cues of "one whole element", from gradient maps summed in integral images.

Every furniture front shares two facts whatever the renderer, material or light:

* **border support** -- each side of a true element lies on a gap or an edge, so most of its
  length has a strong gradient across it (within ±2 px); a fragment has at least one side
  cut through a flat panel (or along a handle that covers a fraction of it);
* **interior crossing** -- a merge of elements is crossed by the gap between them, a straight
  line over (nearly) the whole width or height; handles and texture give short lines.

Gradients are scaled by the image's own 95th percentile (lighting and contrast do not
matter) and read both softly (mean strength along a side) and as coverage (share of the side
above a fixed fraction of that scale), so a strong short handle line and a full-length gap
differ. A compiled loop over boxes reads the integral images: a 2,000-box pool costs a few ms.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

from furniseg.core.types import EdgeMap
from furniseg.ops.boxes import box_sums, integral
from furniseg.ops.images import percentile, smoothed, soft_gradients

BAND = 2  # px either side of a side in which its edge may lie
END = 0.1  # share of a side's length ignored at each end (corners, neighbouring gaps)
COVER_LEVEL = 0.3  # a side pixel "has an edge" above this share of the 95th percentile
N_PER_MAP = 7


def _integrals(gx: np.ndarray, gy: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise cumulative sums of |∂y| max-filtered over ±reach rows (horizontal lines) and
    column-wise ones of |∂x| max-filtered over ±reach columns (vertical lines)."""
    k = 2 * reach + 1
    hy = cv2.dilate(gy.astype(np.float32), np.ones((k, 1), np.uint8)).astype(np.float64)
    vx = cv2.dilate(gx.astype(np.float32), np.ones((1, k), np.uint8)).astype(np.float64)
    ch = np.zeros((hy.shape[0], hy.shape[1] + 1))
    ch[:, 1:] = np.cumsum(hy, axis=1)
    cv = np.zeros((vx.shape[0] + 1, vx.shape[1]))
    cv[1:, :] = np.cumsum(vx, axis=0)
    return ch, cv


@njit(cache=True)
def _middle(x0, y0, x1, y1, end, h, w):  # noqa: ANN001, ANN202
    """The box's middle, ``end`` of its width and height trimmed at each end, as pixel
    spans [xa, xb) and [ya, yb) clipped to an h × w image and at least one pixel long."""
    bw, bh = x1 - x0, y1 - y0
    xa = min(max(int(round(x0 + end * bw)), 0), w - 1)
    xb = min(max(int(round(x1 - end * bw)), xa + 1), w)
    ya = min(max(int(round(y0 + end * bh)), 0), h - 1)
    yb = min(max(int(round(y1 - end * bh)), ya + 1), h)
    return xa, xb, ya, yb


@njit(cache=True)
def _box_cues(ch_s, cv_s, ch_i, cv_i, boxes, end):  # noqa: ANN001, ANN202
    """(N, 6): support of the top, bottom, left and right sides, the strongest interior
    horizontal and vertical line (rows/columns ≥ 15% of the size and 4 px from the sides)."""
    h = ch_s.shape[0]
    w = cv_s.shape[1]
    n = boxes.shape[0]
    out = np.zeros((n, 6))
    for b in range(n):
        x0, y0, x1, y1 = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3]
        bw, bh = x1 - x0, y1 - y0
        xa, xb, ya, yb = _middle(x0, y0, x1, y1, end, h, w)
        r0 = min(max(int(round(y0)), 0), h - 1)
        r1 = min(max(int(round(y1)) - 1, 0), h - 1)
        c0 = min(max(int(round(x0)), 0), w - 1)
        c1 = min(max(int(round(x1)) - 1, 0), w - 1)
        out[b, 0] = (ch_s[r0, xb] - ch_s[r0, xa]) / (xb - xa)
        out[b, 1] = (ch_s[r1, xb] - ch_s[r1, xa]) / (xb - xa)
        out[b, 2] = (cv_s[yb, c0] - cv_s[ya, c0]) / (yb - ya)
        out[b, 3] = (cv_s[yb, c1] - cv_s[ya, c1]) / (yb - ya)
        my = max(4, int(0.15 * bh))
        mx = max(4, int(0.15 * bw))
        best = 0.0
        for r in range(max(int(round(y0)) + my, 0), min(int(round(y1)) - my, h)):
            v = (ch_i[r, xb] - ch_i[r, xa]) / (xb - xa)
            best = max(best, v)
        out[b, 4] = best
        best = 0.0
        for c in range(max(int(round(x0)) + mx, 0), min(int(round(x1)) - mx, w)):
            v = (cv_i[yb, c] - cv_i[ya, c]) / (yb - ya)
            best = max(best, v)
        out[b, 5] = best
    return out


def _cues_of(gx: np.ndarray, gy: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N, 2 × N_PER_MAP) from across-line strength maps (``gx`` for vertical sides,
    ``gy`` for horizontal ones): for soft strength and for coverage, the four side supports
    sorted (weakest first), the strongest interior horizontal and vertical lines, and the
    strongest line relative to the mean side support."""
    feats = []
    for a, b in (
        (gx, gy),
        ((gx > COVER_LEVEL).astype(np.float32), (gy > COVER_LEVEL).astype(np.float32)),
    ):
        ch_s, cv_s = _integrals(a, b, BAND)
        ch_i, cv_i = _integrals(a, b, 1)
        raw = _box_cues(ch_s, cv_s, ch_i, cv_i, boxes, END)
        sides = np.sort(raw[:, :4], axis=1)
        line = raw[:, 4:].max(axis=1)
        feats.append(np.c_[sides, raw[:, 4:], line / (sides.mean(axis=1) + 0.05)])
    return np.concatenate(feats, axis=1)


def valley_maps(m: np.ndarray, sign: float, reach: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Thin valleys of a ``smoothed`` channel across vertical and horizontal lines: how far
    the pixel lies beyond *both* neighbours ``reach`` px either side (the smaller of the two
    differences, times ``sign``, clipped at 0 -- so the flanks of a ridge give nothing),
    scaled by the 99th percentile (valleys are sparse). A gap between two fronts is a
    valley in depth (farther: sign +1) and usually a dark line in the image (sign -1); a
    handle is a ridge in depth (nearer), so this tells a cut along a handle from a border,
    which |gradient| cannot."""
    p = cv2.copyMakeBorder(m, reach, reach, reach, reach, cv2.BORDER_REPLICATE)
    h, w = m.shape
    rows = slice(reach, reach + h)
    cols = slice(reach, reach + w)
    across_cols = np.minimum(sign * (m - p[rows, :w]), sign * (m - p[rows, 2 * reach :]))
    across_rows = np.minimum(sign * (m - p[:h, cols]), sign * (m - p[2 * reach :, cols]))
    out = []
    for r in (across_cols, across_rows):
        r = np.clip(r, 0.0, None)
        scale = percentile(r, 99)
        out.append(
            np.clip(r / scale, 0.0, 1.0).astype(np.float32) if scale > 1e-9 else np.zeros_like(r)
        )
    return out[0], out[1]


def map_cues(img: np.ndarray, boxes: np.ndarray, valley_sign: float = 0.0) -> np.ndarray:
    """(N, 2 × N_PER_MAP) cues of one image channel from its gradients (``_cues_of``), and
    with ``valley_sign`` ≠ 0 another 2 × N_PER_MAP from its thin valleys (``valley_maps``)."""
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    g = smoothed(img)
    feats = [_cues_of(*soft_gradients(g), boxes)]
    if valley_sign:
        feats.append(_cues_of(*valley_maps(g, valley_sign), boxes))
    return np.concatenate(feats, axis=1)


SHAPES = ("full", "scale_free", "none")


def geometry(boxes: np.ndarray, size: tuple[int, int], shape: str = "full") -> np.ndarray:
    """The box's shape: ``full`` (N, 5) width and height relative to the front, log aspect,
    relative area, and the smallest distance of a side to the front's border relative to
    the front's size; ``scale_free`` (N, 2) the log aspect and that distance only (nothing
    says how large the box is); ``none`` (N, 0)."""
    if shape not in SHAPES:
        raise ValueError(f"shape: expected one of {SHAPES}, got {shape!r}")
    fh, fw = size
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if shape == "none":
        return np.zeros((len(b), 0))
    w = np.maximum(b[:, 2] - b[:, 0], 1e-6)
    h = np.maximum(b[:, 3] - b[:, 1], 1e-6)
    gap = np.minimum.reduce([b[:, 0] / fw, b[:, 1] / fh, (fw - b[:, 2]) / fw, (fh - b[:, 3]) / fh])
    if shape == "scale_free":
        return np.c_[np.log(w / h), gap]
    return np.c_[w / fw, h / fh, np.log(w / h), w * h / (fw * fh), gap]


STEP_NEAR, STEP_FAR = 2, 8  # px from a side: the bands either side of it that are compared
STEP_CLIP = 0.2  # m: steps beyond this are the same evidence
N_STEPS = 6


@njit(cache=True)
def _band_mean(ii, r0, r1, c0, c1):  # noqa: ANN001, ANN202
    """Mean of the image over rows [r0, r1) and columns [c0, c1) (clipped), from its 2-D
    integral image; nan when the band is empty."""
    h, w = ii.shape[0] - 1, ii.shape[1] - 1
    r0, r1 = max(r0, 0), min(r1, h)
    c0, c1 = max(c0, 0), min(c1, w)
    if r1 <= r0 or c1 <= c0:
        return np.nan
    s = ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]
    return s / ((r1 - r0) * (c1 - c0))


@njit(cache=True)
def _bands(ii, boxes, near, far, end):  # noqa: ANN001, ANN202
    """(N, 8): per side (top, bottom, left, right), the mean of the image over the band
    ``near``-``far`` px just inside it (columns 0-3), then just outside it (4-7); nan where
    a band is empty or leaves the image."""
    n = boxes.shape[0]
    out = np.zeros((n, 8))
    for b in range(n):
        x0, y0, x1, y1 = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3]
        bw, bh = x1 - x0, y1 - y0
        xa, xb = int(round(x0 + end * bw)), int(round(x1 - end * bw))
        ya, yb = int(round(y0 + end * bh)), int(round(y1 - end * bh))
        t, bo = int(round(y0)), int(round(y1))
        le, ri = int(round(x0)), int(round(x1))
        out[b, 0] = _band_mean(ii, t + near, t + far, xa, xb)
        out[b, 1] = _band_mean(ii, bo - far, bo - near, xa, xb)
        out[b, 2] = _band_mean(ii, ya, yb, le + near, le + far)
        out[b, 3] = _band_mean(ii, ya, yb, ri - far, ri - near)
        out[b, 4] = _band_mean(ii, t - far, t - near, xa, xb)
        out[b, 5] = _band_mean(ii, bo + near, bo + far, xa, xb)
        out[b, 6] = _band_mean(ii, ya, yb, le - far, le - near)
        out[b, 7] = _band_mean(ii, ya, yb, ri + near, ri + far)
    return out


def _box_means(ii: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N,) the mean of the image (its 2-D integral image ``ii``) over each box, clipped
    to the image and at least one pixel."""
    h, w = ii.shape[0] - 1, ii.shape[1] - 1
    c0, r0 = (
        np.clip(np.round(boxes[:, k]).astype(np.int64), 0, n - 1) for k, n in ((0, w), (1, h))
    )
    c1 = np.clip(np.round(boxes[:, 2]).astype(np.int64), c0 + 1, w)
    r1 = np.clip(np.round(boxes[:, 3]).astype(np.int64), r0 + 1, h)
    return box_sums(ii, r0, r1, c0, c1) / ((r1 - r0) * (c1 - c0))


def depth_steps(depth: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N, N_STEPS) signed depth steps at a box's sides: inside minus outside, in metres,
    clipped to ±``STEP_CLIP`` -- the four sides sorted (smallest first; a side at the front's
    border, with nothing outside, counts as 0), the box's mean depth minus the front's
    median, and the mean of the four steps.

    An open shelf is a recess: on every side the inside is farther than the panel around
    it. A box cut through a shelf's contents has one side with the contents (nearer) or
    the back wall on both sides of it; a door or drawer has the front plane on both sides
    (its border is a thin gap, read by the valley cues). Physical units are renderer-free.
    ``depth`` must be filled (no zeros)."""
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    d = np.ascontiguousarray(depth, dtype=np.float64)
    ii = integral(d)
    bands = _bands(ii, boxes, STEP_NEAR, STEP_FAR, END)
    steps = np.nan_to_num(bands[:, :4] - bands[:, 4:], nan=0.0)
    steps = np.sort(np.clip(steps, -STEP_CLIP, STEP_CLIP), axis=1)
    med = float(np.median(d))
    inside = _box_means(ii, boxes)
    return np.c_[steps, np.clip(np.nan_to_num(inside - med), -STEP_CLIP, STEP_CLIP),
                 steps.mean(axis=1)]  # fmt: skip


N_RECESS = 4


def depth_recess(depth: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N, N_RECESS) how far behind a box's nearest surroundings the rest of them and its
    own surface lie: per side, the mean depth of the band just outside it; of the three
    farther sides, how much farther each lies than the nearest one (sorted), and the box's
    mean depth minus the nearest side's (metres, clipped to ±``STEP_CLIP``; a band that
    leaves the front counts as the nearest).

    Whatever lies around a door, a drawer or an open shelf is the carcass or a
    neighbour's face: at one depth all round (a shelf's own surface is far behind it). A
    box cut inside an open shelf -- at the shadow on its back wall, at the crease between
    back and side wall, at its contents -- has a side whose outside is the same cavity,
    far behind the other three. ``depth`` as given (0 = missing: filled from the nearest
    reading)."""
    from furniseg.ops.depth import front_plane_residual

    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    # relief against the robustly fitted plane (mm -> m): a front seen at an angle has no
    # depth slope left; which plane (the faces, or a back wall covering most of the front)
    # does not matter, the figures are differences
    r, _ = front_plane_residual(depth)
    d = np.ascontiguousarray(r / 1000.0, dtype=np.float64)
    ii = integral(d)
    out = _bands(ii, boxes, STEP_NEAR, STEP_FAR, END)[:, 4:]
    near = np.where(np.isnan(out), np.inf, out).min(axis=1)
    near = np.where(np.isfinite(near), near, np.nan)
    out = np.where(np.isnan(out), near[:, None], out)
    rel = np.sort(np.nan_to_num(out - near[:, None]), axis=1)[:, 1:]
    own = np.nan_to_num(_box_means(ii, boxes) - near)
    return np.clip(np.c_[rel, own], -STEP_CLIP, STEP_CLIP)


def edge_layers(edges: EdgeMap) -> list[np.ndarray]:
    """The probability maps of a learned edge map that ``edge_cues`` reads: the per-channel
    layers (``rgb``, ``depth``) when the detector keeps them, else its fused ``strength``."""
    maps = [edges.layers[k] for k in ("rgb", "depth") if k in edges.layers]
    return maps or [edges.strength]


def edge_cues(edges: EdgeMap, boxes: np.ndarray) -> np.ndarray:
    """(N, 2 × N_PER_MAP × maps) border support, coverage and interior crossing read directly
    from each ``edge_layers`` map (an edge probability in [0, 1] is already the
    across-side strength a gradient map only approximates; coverage counts the side pixels
    above 0.3). The learned edges tell a gap from wood grain, a print or a shadow, which the
    gradient cues cannot: trained on held-out edge maps (``_Propose.pools(held_out=True)``),
    never on the edge stage's own training fronts, where it is overconfident."""
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = []
    for m in edge_layers(edges):
        p = np.clip(np.ascontiguousarray(m, dtype=np.float32), 0.0, 1.0)
        out.append(_cues_of(p, p, boxes))
    return np.concatenate(out, axis=1)
