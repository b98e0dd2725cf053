"""Rectangle objectness: does r outline one whole element (not a fragment, not a merge)?

p(l | r, I) (Eq. 1) is normalised over the three labels, so it says which label fits a
rectangle best, never whether the rectangle is an element at all: a third of a door is
"door" with the same confidence as the door. Objectness supplies that missing factor from
the front image alone, with two cues every furniture front shares whatever the renderer:

* **border support** -- each side of a true element lies on a gap or an edge, so most of its
  length has a strong gradient across it (within ±2 px); a fragment has at least one side
  cut through a flat panel;
* **interior crossing** -- a merge of several elements is crossed by the gap between them, a
  straight line over (nearly) the whole width or height, as strong as its borders; handles
  and texture give short or weak lines.

Gradients are scored softly against the image's own 95th percentile (so lighting and
contrast do not matter) and summed in integral images, so a 2,000-box pool costs a few
milliseconds. With depth, the same two cues are also read from the depth gradient (relief
across the side). ``ObjectnessModel.fit`` learns how to combine the cues with a logistic
regression: positives are the true boxes, negatives are jittered, split and merged copies
of them -- exactly the confusions the selection suffers from -- so no threshold is tuned to
one generator. Without training data the fixed combination support × (1 − crossing) is used.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from sklearn.linear_model import LogisticRegression

from furniseg.core.types import Front

_BAND = 2  # px either side of a side in which its edge may lie
_END = 0.1  # share of a side's length ignored at each end (corners, neighbouring gaps)


def _soft_gradients(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|∂x|, |∂y| scaled by their 95th percentiles and clipped to [0, 1]."""
    g = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.0)
    gx = np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3))
    gy = np.abs(cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3))
    out = []
    for a in (gx, gy):
        scale = float(np.percentile(a, 95))
        out.append(np.clip(a / scale, 0.0, 1.0) if scale > 1e-9 else np.zeros_like(a))
    return out[0], out[1]


def _line_images(gx: np.ndarray, gy: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise cumulative sums of |∂y| max-filtered over ±reach rows (horizontal lines) and
    column-wise ones of |∂x| max-filtered over ±reach columns (vertical lines)."""
    k = 2 * reach + 1
    hy = cv2.dilate(gy, np.ones((k, 1), np.uint8))
    vx = cv2.dilate(gx, np.ones((1, k), np.uint8))
    ch = np.zeros((hy.shape[0], hy.shape[1] + 1))
    ch[:, 1:] = np.cumsum(hy, axis=1)
    cv = np.zeros((vx.shape[0] + 1, vx.shape[1]))
    cv[1:, :] = np.cumsum(vx, axis=0)
    return ch, cv


def _cue_features(img: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N, 5): min and mean side support, strongest horizontal and vertical interior line,
    and the strongest interior line relative to the mean side support."""
    h, w = img.shape
    gx, gy = _soft_gradients(img)
    ch_side, cv_side = _line_images(gx, gy, _BAND)
    ch_in, cv_in = _line_images(gx, gy, 1)
    out = np.zeros((len(boxes), 5))
    for n, (x0, y0, x1, y1) in enumerate(np.asarray(boxes, dtype=np.float64)):
        bw, bh = x1 - x0, y1 - y0
        xa = int(np.clip(round(x0 + _END * bw), 0, w - 1))
        xb = int(np.clip(round(x1 - _END * bw), xa + 1, w))
        ya = int(np.clip(round(y0 + _END * bh), 0, h - 1))
        yb = int(np.clip(round(y1 - _END * bh), ya + 1, h))
        rows = [int(np.clip(round(y0), 0, h - 1)), int(np.clip(round(y1) - 1, 0, h - 1))]
        cols = [int(np.clip(round(x0), 0, w - 1)), int(np.clip(round(x1) - 1, 0, w - 1))]
        sides = [(ch_side[r, xb] - ch_side[r, xa]) / (xb - xa) for r in rows]
        sides += [(cv_side[yb, c] - cv_side[ya, c]) / (yb - ya) for c in cols]
        # interior: rows/columns at least 15% of the size (and 4 px) away from the sides
        my, mx = max(4, int(0.15 * bh)), max(4, int(0.15 * bw))
        iy0, iy1 = int(max(round(y0) + my, 0)), int(min(round(y1) - my, h))
        ix0, ix1 = int(max(round(x0) + mx, 0)), int(min(round(x1) - mx, w))
        line_h = line_v = 0.0
        if iy1 > iy0:
            line_h = float(((ch_in[iy0:iy1, xb] - ch_in[iy0:iy1, xa]) / (xb - xa)).max())
        if ix1 > ix0:
            line_v = float(((cv_in[yb, ix0:ix1] - cv_in[ya, ix0:ix1]) / (yb - ya)).max())
        mean_side = float(np.mean(sides))
        out[n] = (min(sides), mean_side, line_h, line_v, max(line_h, line_v) / (mean_side + 0.05))
    return out


def objectness_features(front: Front, boxes: np.ndarray, use_depth: bool = False) -> np.ndarray:
    """(N, 5) image cues, plus (N, 5) depth cues when ``use_depth`` (Front.depth read only
    then; missing readings are filled with the front's median so they add no edges)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    feats = [_cue_features(front.gray, boxes)]
    if use_depth and front.depth is not None:
        d = np.asarray(front.depth, dtype=np.float32).copy()
        valid = d > 0
        d[~valid] = float(np.median(d[valid])) if valid.any() else 0.0
        feats.append(_cue_features(d, boxes))
    return np.concatenate(feats, axis=1)


def heuristic_objectness(feats: np.ndarray) -> np.ndarray:
    """support × (1 − crossing) on the image cues: the untrained fallback."""
    return np.clip(feats[:, 1] * (1.0 - np.clip(feats[:, 4], 0.0, 1.0)), 0.0, 1.0)


def negative_boxes(gt: np.ndarray, size: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Confusions of the true boxes: one side moved by 15-45% of the size (fragment or
    overshoot), a box split at a random position, and the union of two touching boxes."""
    fh, fw = size
    out = []
    for x0, y0, x1, y1 in gt:
        bw, bh = x1 - x0, y1 - y0
        for _ in range(2):
            b = np.array([x0, y0, x1, y1], dtype=np.float64)
            side = int(rng.integers(4))
            step = rng.uniform(0.15, 0.45) * (bw if side % 2 == 0 else bh)
            b[side] += step * (1 if side < 2 else -1) * rng.choice([1, -1])
            out.append(b)
        t = rng.uniform(0.3, 0.7)
        if rng.random() < 0.5:
            out.append([x0, y0, x0 + t * bw, y1])
        else:
            out.append([x0, y0, x1, y0 + t * bh])
    for i in range(len(gt)):
        for j in range(i + 1, len(gt)):
            a, b = gt[i], gt[j]
            gap_x = max(a[0], b[0]) - min(a[2], b[2])
            gap_y = max(a[1], b[1]) - min(a[3], b[3])
            if max(gap_x, gap_y) < 8:  # touching (or nearly): the merge a pool would hold
                out.append(np.concatenate([np.minimum(a[:2], b[:2]), np.maximum(a[2:], b[2:])]))
    boxes = np.asarray(out, dtype=np.float64).reshape(-1, 4)
    boxes[:, [0, 2]] = boxes[:, [0, 2]].clip(0, fw)
    boxes[:, [1, 3]] = boxes[:, [1, 3]].clip(0, fh)
    ok = (boxes[:, 2] - boxes[:, 0] >= 8) & (boxes[:, 3] - boxes[:, 1] >= 8)
    return boxes[ok]


class ObjectnessModel:
    """Logistic regression on ``objectness_features`` (positives: true boxes; negatives:
    ``negative_boxes``), balanced so a typical true box scores well above 0.5."""

    def __init__(self, use_depth: bool = False, seed: int = 0) -> None:
        self.use_depth = use_depth
        self.seed = seed
        self.clf_: LogisticRegression | None = None

    def fit(self, fronts: Sequence[Front]) -> ObjectnessModel:
        rng = np.random.default_rng(self.seed)
        xs, ys = [], []
        for f in fronts:
            gt = np.asarray(f.gt_boxes, dtype=np.float64).reshape(-1, 4)
            if not len(gt):
                continue
            neg = negative_boxes(gt, (f.height, f.width), rng)
            xs.append(objectness_features(f, np.concatenate([gt, neg]), self.use_depth))
            ys.append(np.r_[np.ones(len(gt)), np.zeros(len(neg))])
        self.clf_ = None
        if xs and len(np.unique(np.concatenate(ys))) == 2:
            self.clf_ = LogisticRegression(C=1.0, class_weight="balanced", max_iter=1000)
            self.clf_.fit(np.concatenate(xs), np.concatenate(ys))
        return self

    def predict(self, front: Front, boxes: np.ndarray) -> np.ndarray:
        """(N,) objectness in [0, 1]."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if not len(boxes):
            return np.zeros(0)
        feats = objectness_features(front, boxes, self.use_depth)
        if self.clf_ is None:
            return heuristic_objectness(feats)
        return self.clf_.predict_proba(feats)[:, 1]
