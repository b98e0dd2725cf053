"""``edges=forest``: the supervised semantic edge map of Pohlen et al. [26] (paper §3.1.1).

A per-pixel random forest learns "lies on an IE border" from the training fronts: positives
are pixels within 1 px of a true box outline, negatives pixels more than ``neg_distance``
px from every outline (as many as positives). One forest on RGB features and, with depth
on, one on depth features (``furniseg.plugins.edges.features``); their maps are OR-fused.
As in the release, Canny can be OR-ed in for the acceptance test (``with_canny``), and the
front's outline is always an edge. The thin gap lines between same-coloured IEs are kept
apart as the ``ridge`` layer (``ops/images.py``): OR-ed into ``binary`` they would let
texture take the line budget, so the line detector votes on them with a budget of their own.

Cost control: features are whole-image filters, but the forest only runs on *candidate*
pixels (cheap gradient above ``candidate_threshold``, at most ``max_candidates`` of the
front: a σ=1 gradient is still high 1-2 px off a border); every other pixel is "no edge". Tree size is bounded by
``max_depth`` / ``min_samples_leaf`` so a trained detector stays well under 50 MB.
``n_jobs`` (the run's, passed in by the pipeline) grows the trees in that many threads and runs the
training fronts' filters in as many.

Held-out reuse (``merge_held_out``): when the objectness learns from training pools run with
held-out edge stages (``objectness.edge_cues``), the pipeline fits two forests of this
configuration anyway, each on half of the training fronts. ``fit_from`` then makes the
pipeline's own forest out of theirs -- tree i from half i mod 2, so the ``n_estimators``
trees keep distinct seeds and every front trained some of them -- instead of growing a third
forest on all the fronts. Each tree draws its ``max_samples`` bootstrap rows from half the
fronts' pixels instead of all of them (the same number of rows when a half has that many).
"""

from __future__ import annotations

import copy
import inspect
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Literal

import cv2
import numpy as np
from joblib import effective_n_jobs
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier

from furniseg.core.errors import InputError
from furniseg.core.evaluation import border_mask
from furniseg.core.interfaces import EdgeDetector
from furniseg.core.registry import EDGES
from furniseg.core.types import EdgeMap, Front
from furniseg.ops.images import ridge_mask
from furniseg.plugins.edges.common import add_border, canny_multiscale
from furniseg.plugins.edges.features import depth_features, gather, rgb_features


def candidates(score: np.ndarray, thr: float, max_fraction: float) -> np.ndarray:
    """Flat indices of the pixels the forest looks at (see module doc)."""
    flat = score.ravel()
    if max_fraction < 1.0:
        # a strided subsample gives the quantile to within a fraction of a percent
        thr = max(thr, float(np.quantile(flat[::7], 1.0 - max_fraction)))
    return np.flatnonzero(flat >= thr)


def thin(prob: np.ndarray, thr: float) -> np.ndarray:
    """Pixels >= thr that are maxima of ``prob`` across their own dominant direction, so a
    3-px band of border probability becomes a 1-px line (one Hough line, not three)."""
    p = cv2.GaussianBlur(prob, (0, 0), 1.0)
    gx = cv2.Sobel(p, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(p, cv2.CV_32F, 0, 1, ksize=3)
    up, down = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
    left, right = np.roll(p, 1, axis=1), np.roll(p, -1, axis=1)
    across_rows = (p >= up) & (p >= down)
    across_cols = (p >= left) & (p >= right)
    peak = np.where(np.abs(gy) >= np.abs(gx), across_rows, across_cols)
    return (prob >= thr) & peak


class _Channel:
    """What differs between the RGB and the depth forest: features and candidate rule."""

    def __init__(self, name: str, thr: float) -> None:
        self.name = name
        self.thr = thr

    def features(self, front: Front) -> tuple[list[np.ndarray], np.ndarray]:
        if self.name == "rgb":
            return rgb_features(front.rgb)
        return depth_features(front.depth)


@EDGES.register("forest")
class ForestEdges(EdgeDetector):
    """Random-forest semantic edges on RGB (+ depth), OR-fused (see module doc)."""

    def __init__(
        self,
        estimator: Literal["random_forest", "extra_trees"] = "random_forest",
        n_estimators: int = 24,
        max_depth: int = 18,
        min_samples_leaf: int = 8,
        max_features: float = 0.3,
        max_samples: int = 40000,
        samples_per_image: int = 1500,
        neg_distance: int = 2,
        threshold: float = 0.5,
        thin_edges: bool = True,
        candidate_threshold: float = 0.08,
        depth_candidate_threshold: float = 0.5,
        max_candidates: float = 0.25,
        with_canny: bool = True,
        canny_scales: tuple[float, ...] = (0.75, 1.3),
        border: int = 1,
        ridge_sigma: float = 2.0,
        ridge_k: float = 5.0,
        seed: int = 0,
        merge_held_out: bool = False,
        use_depth: bool = False,
        n_jobs: int = 1,
    ) -> None:
        self.estimator = estimator
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.max_features = max_features
        self.max_samples = max_samples
        self.samples_per_image = samples_per_image
        self.neg_distance = neg_distance
        self.threshold = threshold
        self.thin_edges = thin_edges
        self.candidate_threshold = candidate_threshold
        self.depth_candidate_threshold = depth_candidate_threshold
        self.max_candidates = max_candidates
        self.with_canny = with_canny
        self.canny_scales = canny_scales
        self.border = border
        self.ridge_sigma = ridge_sigma
        self.ridge_k = ridge_k
        self.seed = seed
        self.merge_held_out = merge_held_out
        self.use_depth = use_depth
        self.n_jobs = n_jobs

    def _channels(self) -> list[_Channel]:
        chans = [_Channel("rgb", self.candidate_threshold)]
        if self.use_depth:  # with depth off the depth forest is never built nor read
            chans.append(_Channel("depth", self.depth_candidate_threshold))
        return chans

    def _new_forest(self, n_samples: int) -> RandomForestClassifier | ExtraTreesClassifier:
        cls = RandomForestClassifier if self.estimator == "random_forest" else ExtraTreesClassifier
        return cls(
            n_estimators=self.n_estimators,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            max_features=self.max_features,
            bootstrap=True,
            max_samples=min(self.max_samples, n_samples),
            n_jobs=1,
            random_state=self.seed,
        )

    def _training_pixels(
        self, front: Front, cand: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Balanced positive/negative flat indices of one front (see module doc)."""
        h, w = front.height, front.width
        outline = border_mask(front.gt_boxes, (h, w)).astype(np.uint8)
        pos_m = cv2.dilate(outline, np.ones((3, 3), np.uint8)) > 0
        k = 2 * self.neg_distance + 1
        neg_m = cv2.dilate(outline, np.ones((k, k), np.uint8)) == 0
        # the front's own outline is always an edge: nothing to learn there
        inner = np.zeros((h, w), bool)
        m = self.neg_distance + 2
        inner[m : h - m, m : w - m] = True
        in_cand = np.zeros(h * w, bool)
        in_cand[cand] = True
        pos = np.flatnonzero(pos_m.ravel() & inner.ravel())
        # negatives from the candidates: elsewhere the answer is "no edge" without asking
        neg = np.flatnonzero(neg_m.ravel() & inner.ravel() & in_cand)
        n = min(len(pos), self.samples_per_image)
        if n == 0 or len(neg) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return rng.choice(pos, n, replace=False), rng.choice(neg, min(n, len(neg)), replace=False)

    def fit(self, fronts: Sequence[Front]) -> ForestEdges:
        rng = np.random.default_rng(self.seed)
        self.forests_ = {}
        for ch in self._channels():
            xs, ys = [], []
            usable = [
                f
                for f in fronts
                if len(f.gt_boxes) and not (ch.name == "depth" and f.depth is None)
            ]
            for front, (maps, cand) in zip(usable, self._maps(usable, ch), strict=True):
                pos, neg = self._training_pixels(front, cand, rng)
                if len(pos) == 0:
                    continue
                xs.append(gather(maps, np.concatenate([pos, neg])))
                ys.append(np.r_[np.ones(len(pos), np.int8), np.zeros(len(neg), np.int8)])
            if not xs:
                raise InputError(
                    f"edges=forest: no training front has ground-truth boxes{' and depth' if ch.name == 'depth' else ''}"
                )
            X, y = np.concatenate(xs), np.concatenate(ys)
            # trees grown in n_jobs threads (the same trees: each has its own seed), then
            # back to one thread: detect() runs inside the run's per-image workers
            forest = self._new_forest(len(y)).set_params(n_jobs=self.n_jobs)
            self.forests_[ch.name] = forest.fit(X, y).set_params(n_jobs=1)
        return self

    def fit_from(self, parts: Sequence[EdgeDetector]) -> bool:
        """With ``merge_held_out``, become the forest of ``parts`` -- fitted forests of this
        configuration, each on its own subset of the training fronts (the pipeline's
        held-out edge stages) -- with tree i of part i mod len(parts) (see module doc);
        True when done. False, changing nothing, when the option is off or a part is not a
        fitted forest of the same configuration and channels: then ``fit`` it is."""
        if not self.merge_held_out or not parts:
            return False
        mine = _params(self)
        if any(not isinstance(p, ForestEdges) or _params(p) != mine for p in parts):
            return False
        forests = {}
        for ch in self._channels():
            own = [getattr(p, "forests_", {}).get(ch.name) for p in parts]
            if any(f is None or len(f.estimators_) < self.n_estimators for f in own):
                return False
            first = own[0]
            if any(
                not np.array_equal(f.classes_, first.classes_)
                or f.n_features_in_ != first.n_features_in_
                for f in own
            ):
                return False
            forest = copy.copy(first)  # the fitted attributes (classes, outputs), new trees
            forest.estimators_ = [
                own[i % len(own)].estimators_[i] for i in range(self.n_estimators)
            ]
            forests[ch.name] = forest
        self.forests_ = forests
        return True

    def _maps(
        self, fronts: Sequence[Front], ch: _Channel
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(feature maps, candidate pixels) of each front, in order. With ``n_jobs`` > 1 the
        fronts' filters run in that many threads (OpenCV and numpy release the GIL: 1.5x
        on two cores), at most twice as many fronts' maps in memory; the pixels are then
        drawn in order, so the forest is the same for any ``n_jobs``."""

        n = effective_n_jobs(self.n_jobs)
        if n <= 1 or len(fronts) < 2:
            yield from (self._candidate_maps(f, ch) for f in fronts)
            return
        with ThreadPoolExecutor(n) as pool:
            pending: deque[Future[tuple[np.ndarray, np.ndarray]]] = deque()
            for front in fronts:
                pending.append(pool.submit(self._candidate_maps, front, ch))
                if len(pending) >= 2 * n:
                    yield pending.popleft().result()
            while pending:
                yield pending.popleft().result()

    def _candidate_maps(self, front: Front, ch: _Channel) -> tuple[np.ndarray, np.ndarray]:
        """(feature maps, flat indices of the candidate pixels) of one front and channel."""
        maps, score = ch.features(front)
        return maps, candidates(score, ch.thr, self.max_candidates)

    def _probability(self, front: Front, ch: _Channel) -> np.ndarray:
        h, w = front.height, front.width
        maps, cand = self._candidate_maps(front, ch)
        prob = np.zeros(h * w, np.float32)
        if cand.size:
            forest = self.forests_[ch.name]
            prob[cand] = forest.predict_proba(gather(maps, cand))[:, 1]
        return prob.reshape(h, w)

    def detect(self, front: Front) -> EdgeMap:
        if not hasattr(self, "forests_"):
            raise RuntimeError("edges=forest: detect() before fit()")
        layers: dict[str, np.ndarray] = {}
        strength = np.zeros((front.height, front.width), np.float32)
        binary = np.zeros((front.height, front.width), bool)
        for ch in self._channels():
            if ch.name == "depth" and front.depth is None:
                continue
            p = self._probability(front, ch)
            layers[ch.name] = p
            strength = np.maximum(strength, p)
            b = thin(p, self.threshold) if self.thin_edges else p >= self.threshold
            layers[f"{ch.name}_binary"] = b
            binary |= b
        binary = add_border(binary, self.border)
        layers["forest"] = binary.copy()
        if self.ridge_k > 0:
            layers["ridge"] = ridge_mask(front.gray, self.ridge_sigma, self.ridge_k)
        if self.with_canny:
            canny = canny_multiscale(front.gray, tuple(self.canny_scales))
            layers["canny"] = canny
            binary = binary | canny
        return EdgeMap(strength=strength, binary=binary, layers=layers)


def _params(edges: ForestEdges) -> dict[str, object]:
    """The configuration of a forest detector (every parameter but ``n_jobs``)."""
    names = inspect.signature(ForestEdges.__init__).parameters
    return {k: getattr(edges, k, None) for k in names if k not in ("self", "n_jobs")}
