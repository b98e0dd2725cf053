"""``handles=learned``: candidate handle regions per element, scored by a learned classifier.

Per front, a few per-pixel "handle-like" maps (full front resolution):

* RGB: the black-hat and top-hat of the (lightly smoothed) grey image at two kernel sizes
  (a fraction of the front's long side), and (``both``) their maximum: dark and bright
  structures narrower than the kernel in at least one direction -- bars, knobs, cups,
  grips, lips; with ``colour`` the top-hat of each pixel's Lab distance from its element's
  dominant colour (a gold or black bar on a front of like brightness).
* depth (with ``use_depth``): the protrusion above the local front plane (grey-level
  closing minus the depth) and the recess below it (depth minus the opening), missing
  readings filled from their neighbours first.

Candidates inside each element box (shrunk by a thin ring, so that the element's own
border gaps do not count): the connected components of each map thresholded at a few
fractions of the map's maximum in the element, deduplicated. Each candidate gets features
(its size, aspect and position relative to the element, which maps produced it and how
often, the mean of every map inside it and around it and relative to the element's peak,
grey contrast, the sharpness of each side, the element's label, size and aspect). Learned
on the candidates of the training fronts' true boxes, all gradient-boosted trees:

1. a quick screen (near a true handle, IoU > ``reg_iou``, or not): detection goes on with
   each element's best ``screen_keep`` candidates only;
2. box refinement: four regressors of the side offsets (the rendered handle's shadow and
   sides make a component larger than the annotated face), cross-fitted in training so
   the classifier sees refinements as good as at test time;
3. the classifier: refined IoU > ``iou_pos`` with a true handle (near misses down to
   ``iou_neg`` left out of training).

At detect time the refined candidates above ``threshold`` are kept best first with
non-maximum suppression, at most ``max_door_handles`` on a door and ``max_handles`` on a
drawer, clipped to the element; shelves get none. Prediction walks the trees in a small
compiled loop (sklearn's OpenMP predictor costs milliseconds per tree on small batches on
a loaded machine).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from furniseg.core.geometry import box_iou, moved_boxes
from furniseg.core.interfaces import HandleDetector
from furniseg.core.registry import HANDLES
from furniseg.core.types import Front
from furniseg.ops.boxes import box_sums
from furniseg.ops.images import threshold_components
from furniseg.ops.trees import fit_boosting, flatten_boosting, raw_predict

_EMPTY = np.zeros((0, 4), dtype=np.float64)


def _odd(n: float) -> int:
    return max(3, int(round(n)) | 1)


def _true_handles(front: Front, j: int) -> np.ndarray | None:
    """Front ``front``'s true handles of box ``j``, None when the dataset records none."""
    if j >= len(front.gt_attrs) or "handles" not in front.gt_attrs[j]:
        return None
    return np.asarray(front.gt_attrs[j]["handles"], dtype=np.float64).reshape(-1, 4)


@HANDLES.register("learned")
class LearnedHandles(HandleDetector):
    def __init__(
        self,
        use_depth: bool = False,
        kernels: tuple[float, ...] = (0.03, 0.07),
        thresholds: tuple[float, ...] = (0.2, 0.35, 0.55),
        ring: float = 0.01,
        ring_px: float = 1.5,
        min_area_px: int = 4,
        max_components: int = 5,
        depth_floor_m: float = 0.004,
        iou_pos: float = 0.5,
        iou_neg: float = 0.3,
        both: bool = True,
        colour: bool = True,
        screen_iter: int = 60,
        screen_keep: int = 8,
        refine: bool = True,
        reg_iou: float = 0.25,
        reg_iter: int = 150,
        threshold: float = 0.1,
        nms_iou: float = 0.2,
        max_handles: int = 2,
        max_door_handles: int = 1,
        max_iter: int = 300,
        learning_rate: float = 0.08,
        max_leaf_nodes: int = 31,
        min_samples_leaf: int = 20,
        jitter_views: int = 1,
        jitter: float = 0.06,
        seed: int = 0,
    ) -> None:
        self.jitter_views = jitter_views
        self.jitter = jitter
        self.use_depth = use_depth
        self.kernels = kernels
        self.thresholds = thresholds
        self.ring = ring
        self.ring_px = ring_px
        self.min_area_px = min_area_px
        self.max_components = max_components
        self.depth_floor_m = depth_floor_m
        self.iou_pos = iou_pos
        self.iou_neg = iou_neg
        self.both = both
        self.colour = colour
        self.screen_iter = screen_iter
        self.screen_keep = screen_keep
        self.refine = refine
        self.reg_iou = reg_iou
        self.reg_iter = reg_iter
        self.threshold = threshold
        self.nms_iou = nms_iou
        self.max_handles = max_handles
        self.max_door_handles = max_door_handles
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.min_samples_leaf = min_samples_leaf
        self.seed = seed

    # ------------------------------------------------------------------ maps
    def _maps(
        self, front: Front, inner: np.ndarray, active: list[int]
    ) -> tuple[list[np.ndarray], list[float]]:
        """The handle-like maps of a front (full resolution) and each one's floor (a
        response below it is noise)."""
        gray = cv2.GaussianBlur(front.gray, (3, 3), 0)
        long_side = max(front.height, front.width)
        maps: list[np.ndarray] = []
        floors: list[float] = []
        if self.colour:
            # how far each pixel's colour is from its element's dominant one: a gold or
            # black handle on a front of like brightness shows here, not in the grey image
            lab = cv2.cvtColor(cv2.GaussianBlur(front.rgb, (3, 3), 0), cv2.COLOR_RGB2Lab)
            lab = lab.astype(np.float32)
            dist = np.zeros(lab.shape[:2], dtype=np.float32)
            for e in active:
                x0, y0, x1, y1 = inner[e]
                crop = lab[y0:y1, x0:x1]
                diff = crop - np.median(crop[::3, ::3].reshape(-1, 3), axis=0)
                dist[y0:y1, x0:x1] = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
            k = cv2.getStructuringElement(
                cv2.MORPH_RECT, (_odd(max(self.kernels) * long_side),) * 2
            )
            maps.append(cv2.morphologyEx(dist, cv2.MORPH_TOPHAT, k))
            floors.append(8.0)
        for frac in self.kernels:
            k = cv2.getStructuringElement(cv2.MORPH_RECT, (_odd(frac * long_side),) * 2)
            dark = cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, k)
            bright = cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, k)
            maps += [dark, bright]
            floors += [6.0, 6.0]
            if self.both:  # a metal bar: its highlight and its shadow are one handle
                maps.append(cv2.max(dark, bright))
                floors.append(6.0)
        if self.use_depth and front.depth is not None:
            d = np.asarray(front.depth, dtype=np.float32)
            filled = d
            if not (d > 0).all():
                valid = (d > 0).astype(np.float32)
                num = cv2.boxFilter(d * valid, -1, (7, 7), normalize=False)
                den = cv2.boxFilter(valid, -1, (7, 7), normalize=False)
                fill = float(np.median(d[::4, ::4][d[::4, ::4] > 0])) if (d > 0).any() else 1.0
                filled = np.where(
                    valid > 0, d, np.where(den > 0, num / np.maximum(den, 1e-6), fill)
                ).astype(np.float32)
            smooth = cv2.GaussianBlur(cv2.medianBlur(filled, 5), (0, 0), 1.0)
            k = cv2.getStructuringElement(
                cv2.MORPH_RECT, (_odd(max(self.kernels) * long_side),) * 2
            )
            maps.append(np.clip(cv2.morphologyEx(smooth, cv2.MORPH_CLOSE, k) - smooth, 0, 0.08))
            maps.append(np.clip(smooth - cv2.morphologyEx(smooth, cv2.MORPH_OPEN, k), 0, 0.08))
            floors += [self.depth_floor_m, self.depth_floor_m]
        return maps, floors

    def _inner(self, boxes: np.ndarray, h: int, w: int) -> np.ndarray:
        """(N, 4) int inner rectangles [x0, y0, x1, y1) of the boxes (a thin ring off)."""
        bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
        mx, my = self.ring * bw + self.ring_px, self.ring * bh + self.ring_px
        x0 = np.clip(np.ceil(boxes[:, 0] + mx), 0, w - 1).astype(int)
        x1 = np.clip(np.floor(boxes[:, 2] - mx), x0 + 1, w).astype(int)
        y0 = np.clip(np.ceil(boxes[:, 1] + my), 0, h - 1).astype(int)
        y1 = np.clip(np.floor(boxes[:, 3] - my), y0 + 1, h).astype(int)
        return np.stack([x0, y0, x1, y1], axis=1)

    # ------------------------------------------------------------ candidates
    def _candidates(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, 4) candidate boxes, (M,) index of their element, (M, F) features."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        labels = np.asarray(labels).reshape(-1)
        h, w = front.height, front.width
        inner = self._inner(boxes, h, w)
        active = [
            e
            for e in range(len(boxes))
            if int(labels[e]) != 2
            and inner[e, 2] - inner[e, 0] >= 2
            and inner[e, 3] - inner[e, 1] >= 2
        ]
        maps, floors = self._maps(front, inner, active)
        n_maps = len(maps)
        tops = np.zeros((len(boxes), n_maps))
        owner_img = np.full((h, w), -1, dtype=np.int32)
        for e in active:
            x0, y0, x1, y1 = inner[e]
            owner_img[y0:y1, x0:x1] = e
        fracs = np.asarray(self.thresholds, dtype=np.float64)
        found: list[np.ndarray] = []
        for m, (mp, floor) in enumerate(zip(maps, floors, strict=True)):
            # each element's pixels are cut at fractions of the element's peak
            top_img = np.full((h, w), np.inf, dtype=np.float32)
            for e in active:
                x0, y0, x1, y1 = inner[e]
                top = float(mp[y0:y1, x0:x1].max())
                tops[e, m] = top
                if top > floor:
                    top_img[y0:y1, x0:x1] = top
            img = np.ascontiguousarray(mp, dtype=np.float32)
            st = threshold_components(img, top_img, float(floor), fracs, self.min_area_px)
            if len(st) == 0:
                continue
            # a component belongs to the element that holds its centre
            cx = np.clip(st[:, 1] + (st[:, 3] - st[:, 1]) // 2, 0, w - 1)
            cy = np.clip(st[:, 2] + (st[:, 4] - st[:, 2]) // 2, 0, h - 1)
            own = owner_img[cy, cx].astype(np.int64)
            keep = own >= 0
            st, own = st[keep], own[keep]
            if len(st) == 0:
                continue
            # each element's largest components per threshold (ties: the first in raster
            # order)
            order = np.lexsort((st[:, 6], -st[:, 5], own, st[:, 0]))
            st, own = st[order], own[order]
            group = st[:, 0] * len(boxes) + own
            first = np.r_[0, np.flatnonzero(np.diff(group)) + 1]
            rank = np.arange(len(st)) - np.repeat(first, np.diff(np.r_[first, len(st)]))
            sel = rank < self.max_components
            st, own, rank = st[sel], own[sel], rank[sel]
            bw, bh = st[:, 3] - st[:, 1], st[:, 4] - st[:, 2]
            found.append(
                np.column_stack(
                    [own, st[:, 1:5], np.full(len(st), m), st[:, 0], st[:, 5] / (bw * bh), rank]
                )
            )
        if not found:
            return _EMPTY.copy(), np.zeros(0, dtype=np.int64), np.zeros((0, 0))
        allc = np.concatenate(found)
        _, idx, counts = np.unique(allc[:, :5], axis=0, return_index=True, return_counts=True)
        allc = allc[idx]
        own = allc[:, 0].astype(np.int64)
        cb = allc[:, 1:5].astype(np.float64)
        src = np.column_stack([allc[:, 5:], counts])
        feats = self._features(front, boxes, labels, cb, own, src, maps, tops)
        return cb, own, feats

    def _features(
        self,
        front: Front,
        boxes: np.ndarray,
        labels: np.ndarray,
        cb: np.ndarray,
        own: np.ndarray,
        src: np.ndarray,
        maps: list[np.ndarray],
        tops: np.ndarray,
    ) -> np.ndarray:
        h, w = front.height, front.width
        eb = boxes[own]
        ew = np.maximum(eb[:, 2] - eb[:, 0], 1.0)
        eh = np.maximum(eb[:, 3] - eb[:, 1], 1.0)
        cw = cb[:, 2] - cb[:, 0]
        ch = cb[:, 3] - cb[:, 1]
        cx = ((cb[:, 0] + cb[:, 2]) / 2 - eb[:, 0]) / ew
        cy = ((cb[:, 1] + cb[:, 3]) / 2 - eb[:, 1]) / eh
        lab = labels[own].astype(np.float64)
        # the candidate and a surrounding ring as integer pixel ranges
        ix0, iy0 = cb[:, 0].astype(int), cb[:, 1].astype(int)
        ix1, iy1 = cb[:, 2].astype(int), cb[:, 3].astype(int)
        pad = np.maximum(3, (0.5 * np.minimum(cw, ch)).astype(int))
        ox0, oy0 = np.clip(ix0 - pad, 0, w), np.clip(iy0 - pad, 0, h)
        ox1, oy1 = np.clip(ix1 + pad, 0, w), np.clip(iy1 + pad, 0, h)
        a_in = np.maximum((ix1 - ix0) * (iy1 - iy0), 1)
        a_out = np.maximum((ox1 - ox0) * (oy1 - oy0) - a_in, 1)
        cols = [
            lab,
            ew / w,
            eh / h,
            np.log(ew / eh),
            cw / ew,
            ch / eh,
            np.log(cw),
            np.log(ch),
            np.log(cw / ch),
            cx,
            cy,
            np.minimum(cx, 1 - cx),
            np.abs(cx - 0.5),
            np.minimum(cy, 1 - cy),
            np.bincount(own, minlength=len(boxes))[own].astype(np.float64),
        ]
        cols += [src[:, i] for i in range(src.shape[1])]
        integrals = []
        for m, img in enumerate(maps):
            ii = cv2.integral(img, sdepth=cv2.CV_64F)
            integrals.append(ii)
            s_in = box_sums(ii, iy0, iy1, ix0, ix1)
            s_out = box_sums(ii, oy0, oy1, ox0, ox1) - s_in
            m_in, m_out = s_in / a_in, s_out / a_out
            cols += [m_in, m_in - m_out, m_in / np.maximum(tops[own, m], 1e-6)]
        ii_g, ii2 = cv2.integral2(front.gray, sdepth=cv2.CV_64F, sqdepth=cv2.CV_64F)
        g_in = box_sums(ii_g, iy0, iy1, ix0, ix1) / a_in
        g_out = (box_sums(ii_g, oy0, oy1, ox0, ox1) - g_in * a_in) / a_out
        var = box_sums(ii2, iy0, iy1, ix0, ix1) / a_in - g_in**2
        cols += [g_in, g_in - g_out, np.sqrt(np.clip(var, 0, None))]
        # the one-pixel strips just inside and just outside each side, relative to the
        # candidate's contrast with its surround: how sharp each side is (box refinement)
        sides = []
        for r0, r1, c0, c1, q0, q1, d0, d1 in (
            (iy0, iy1, ix0, ix0 + 1, iy0, iy1, ix0 - 1, ix0),
            (iy0, iy1, ix1 - 1, ix1, iy0, iy1, ix1, ix1 + 1),
            (iy0, iy0 + 1, ix0, ix1, iy0 - 1, iy0, ix0, ix1),
            (iy1 - 1, iy1, ix0, ix1, iy1, iy1 + 1, ix0, ix1),
        ):
            r0, r1, q0, q1 = (np.clip(v, 0, h) for v in (r0, r1, q0, q1))
            c0, c1, d0, d1 = (np.clip(v, 0, w) for v in (c0, c1, d0, d1))
            a1 = np.maximum((r1 - r0) * (c1 - c0), 1)
            a2 = np.maximum((q1 - q0) * (d1 - d0), 1)
            sides.append((r0, r1, c0, c1, a1, q0, q1, d0, d1, a2))
        for ii in (ii_g, integrals[0], integrals[1]):
            c_in = box_sums(ii, iy0, iy1, ix0, ix1) / a_in
            c_out = (box_sums(ii, oy0, oy1, ox0, ox1) - c_in * a_in) / a_out
            span = c_in - c_out
            span = np.where(np.abs(span) < 1e-3, 1e-3, span)
            for r0, r1, c0, c1, a1, q0, q1, d0, d1, a2 in sides:
                cols.append((box_sums(ii, r0, r1, c0, c1) / a1 - c_out) / span)
                cols.append((box_sums(ii, q0, q1, d0, d1) / a2 - c_out) / span)
        return np.nan_to_num(np.stack(cols, axis=1), nan=0.0, posinf=0.0, neginf=0.0)

    # --------------------------------------------------------------- fit/detect
    def _boost(self, x: np.ndarray, y: np.ndarray, regressor: bool) -> Any:
        common = dict(
            learning_rate=self.learning_rate,
            max_leaf_nodes=self.max_leaf_nodes,
            min_samples_leaf=self.min_samples_leaf,
            l2_regularization=1.0,
            early_stopping=False,
            random_state=self.seed,
        )
        n_iter = self.reg_iter if regressor else self.max_iter
        return fit_boosting(x, y, regressor=regressor, max_iter=n_iter, **common)

    def _fit_refiner(self, x: np.ndarray, t: np.ndarray) -> list[dict[str, np.ndarray]]:
        return [flatten_boosting(self._boost(x, t[:, k], True)) for k in range(4)]

    @staticmethod
    def _refine(
        trees: list[dict[str, np.ndarray]] | None, cb: np.ndarray, x: np.ndarray
    ) -> np.ndarray:
        if trees is None or len(cb) == 0:
            return cb
        off = np.column_stack([raw_predict(tr, x)[:, 0] for tr in trees])
        off = np.clip(off, -0.5, 0.5)
        size = np.column_stack([cb[:, 2] - cb[:, 0], cb[:, 3] - cb[:, 1]] * 2)
        out = cb + off[:, [0, 1, 2, 3]] * size[:, [0, 1, 0, 1]]
        out[:, 2] = np.maximum(out[:, 2], out[:, 0] + 1.0)
        out[:, 3] = np.maximum(out[:, 3], out[:, 1] + 1.0)
        return out

    @staticmethod
    def _refined_features(x: np.ndarray, rb: np.ndarray, cb: np.ndarray) -> np.ndarray:
        rw, rh = rb[:, 2] - rb[:, 0], rb[:, 3] - rb[:, 1]
        cw, ch = cb[:, 2] - cb[:, 0], cb[:, 3] - cb[:, 1]
        return np.column_stack([x, np.log(rw), np.log(rh), np.log(rw / rh), rw / cw, rh / ch])

    def fit(self, fronts: Sequence[Front]) -> LearnedHandles:
        rows: list[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        rng = np.random.default_rng(self.seed)
        views = []
        for fi, front in enumerate(fronts):
            keep = [j for j in range(len(front.gt_boxes)) if _true_handles(front, j) is not None]
            if not keep:
                continue
            boxes = np.asarray(front.gt_boxes, dtype=np.float64)[keep]
            views.append((fi, front, keep, boxes))
            # the selected boxes a test front gives are a few per cent off the true ones:
            # views of the front with its boxes moved so, the handles the same
            for _ in range(self.jitter_views):
                move = rng.uniform(-self.jitter, self.jitter, boxes.shape)
                views.append((fi, front, keep, moved_boxes(boxes, move)))
        for fi, front, keep, boxes in views:
            labels = np.asarray(front.gt_labels)[keep]
            cb, own, feats = self._candidates(front, boxes, labels)
            if len(cb) == 0:
                continue
            match = np.full((len(cb), 4), np.nan)
            for e, j in enumerate(keep):
                sel = np.flatnonzero(own == e)
                true = _true_handles(front, j)
                if len(sel) and true is not None and len(true):
                    iou = box_iou(cb[sel], true)
                    ok = iou.max(axis=1) > self.reg_iou
                    match[sel[ok]] = true[iou[ok].argmax(axis=1)]
            rows.append((fi, cb, feats, match, own))
        self.model_: Any = None
        self.trees_: dict[str, np.ndarray] | None = None
        self.refiner_: list[dict[str, np.ndarray]] | None = None
        self.screen_: dict[str, np.ndarray] | None = None
        self.n_train_: int = int(sum(len(r[1]) for r in rows))
        if not rows:
            return self
        cb = np.concatenate([r[1] for r in rows])
        x = np.concatenate([r[2] for r in rows])
        match = np.concatenate([r[3] for r in rows])
        # halves of the fronts (all views of a front in one half)
        rank = {f: k for k, f in enumerate(dict.fromkeys(r[0] for r in rows))}
        fold = np.concatenate([np.full(len(r[1]), rank[r[0]] % 2) for r in rows])
        has = ~np.isnan(match[:, 0])
        size = np.column_stack([cb[:, 2] - cb[:, 0], cb[:, 3] - cb[:, 1]] * 2)[:, [0, 1, 0, 1]]
        target = np.where(has[:, None], (np.nan_to_num(match) - cb) / size, 0.0)
        self.screen_ = None
        if self.screen_iter > 0 and 0 < has.sum() < len(has):
            # a quick first look: which candidates lie near a handle at all; detection
            # refines and scores only each element's best few of them
            screen = fit_boosting(
                x,
                has.astype(np.int64),
                max_iter=self.screen_iter,
                learning_rate=0.15,
                max_leaf_nodes=15,
                min_samples_leaf=self.min_samples_leaf,
                early_stopping=False,
                random_state=self.seed,
            )
            self.screen_ = flatten_boosting(screen)
        rb = cb.copy()
        if self.refine and has.sum() >= 20:
            # cross-fitted: each half's boxes refined by a refiner that never saw them, so
            # the classifier learns on refinements as good as at test time
            for k in (0, 1):
                tr = has & (fold != k)
                if tr.sum() >= 10:
                    te = fold == k
                    rb[te] = self._refine(self._fit_refiner(x[tr], target[tr]), cb[te], x[te])
            self.refiner_ = self._fit_refiner(x[has], target[has])
        best = np.zeros(len(cb))
        best[has] = np.diag(box_iou(rb[has], match[has])) if has.any() else 0.0
        # near misses (between the two IoUs) teach nothing clear: left out
        use = (best > self.iou_pos) | (best <= self.iou_neg)
        y = (best[use] > self.iou_pos).astype(np.int64)
        if len(np.unique(y)) == 2:
            xr = self._refined_features(x, rb, cb)
            self.model_ = self._boost(xr[use], y, False)
            self.trees_ = flatten_boosting(self.model_)
        return self

    def score(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every candidate: its box, element index and handle probability."""
        cb, own, feats = self._candidates(front, boxes, labels)
        if len(cb) == 0 or getattr(self, "trees_", None) is None:
            return cb, own, np.zeros(len(cb))
        screen = getattr(self, "screen_", None)
        if screen is not None and self.screen_keep > 0:
            first = raw_predict(screen, feats)[:, 0]
            order = np.lexsort((-first, own))
            start = np.r_[0, np.flatnonzero(np.diff(own[order])) + 1]
            rank = np.arange(len(order)) - np.repeat(start, np.diff(np.r_[start, len(order)]))
            sel = np.sort(order[rank < self.screen_keep])
            cb, own, feats = cb[sel], own[sel], feats[sel]
        rb = self._refine(self.refiner_, cb, feats)
        raw = raw_predict(self.trees_, self._refined_features(feats, rb, cb))[:, 0]
        return rb, own, 1.0 / (1.0 + np.exp(-raw))

    def detect(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> list[np.ndarray]:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        out = [_EMPTY.copy() for _ in range(len(boxes))]
        if getattr(self, "trees_", None) is None or len(boxes) == 0:
            return out
        cb, own, prob = self.score(front, boxes, labels)
        for e in np.unique(own):
            sel = np.flatnonzero((own == e) & (prob >= self.threshold))
            if len(sel) == 0:
                continue
            sel = sel[np.argsort(-prob[sel])]
            limit = self.max_door_handles if int(labels[e]) == 0 else self.max_handles
            kept: list[int] = []
            for i in sel:
                if len(kept) >= limit:
                    break
                if kept and box_iou(cb[i], cb[kept]).max() > self.nms_iou:
                    continue
                if kept and _centre_inside(cb[i], cb[kept]):
                    continue
                kept.append(int(i))
            box = boxes[e]
            found = cb[kept].copy()  # the refinement may reach past the element's sides
            found[:, [0, 2]] = np.clip(found[:, [0, 2]], box[0], box[2])
            found[:, [1, 3]] = np.clip(found[:, [1, 3]], box[1], box[3])
            out[e] = found
        return out


def _centre_inside(box: np.ndarray, others: np.ndarray) -> bool:
    """Whether ``box`` holds the centre of any of ``others`` or its centre lies in one."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    ox, oy = (others[:, 0] + others[:, 2]) / 2, (others[:, 1] + others[:, 3]) / 2
    a = (others[:, 0] <= cx) & (cx <= others[:, 2]) & (others[:, 1] <= cy) & (cy <= others[:, 3])
    b = (box[0] <= ox) & (ox <= box[2]) & (box[1] <= oy) & (oy <= box[3])
    return bool((a | b).any())
