"""``objectness=learned``: a classifier of "is this proposal one whole element", trained on
the real proposal pools of the training images.

p(l | r, I) (Eq. 1) is normalised over the three labels, so it says which label fits a
rectangle best, never whether the rectangle is an element at all: a third of a door is
"door" with the same confidence as the door. On real pools that is the selection's main
error (fragments and merges of elements, see docs/selection.md). This stage supplies the
missing factor P(r is an element | I), multiplied into the entry weights.

Training data are exactly the confusions selection meets: the fitted edge, line, proposal
and augmentation stages are run on the training fronts (at most ``fit_images``); a proposal is
positive when its IoU with a true element exceeds ``iou`` (the evaluation's criterion),
and the true boxes are added as positives. The features are renderer-independent cues
(``cues.py``: border support, coverage and interior crossing lines of the image's
gradients and thin dark lines and, with depth, of the depth map's gradients and recesses,
plus the box's shape relative to the front) and, with ``edge_cues``, the same cues read
from the learned edge map, which tells a gap from texture. On its own training images the
edge forest is overconfident, so those cues are learned from pools whose edge maps come
from edge stages fitted on the other half of the training fronts (the pools themselves
then look like test pools too). The classifier is a
gradient-boosted tree ensemble (scikit-learn's HistGradientBoosting), balanced so that a
typical element scores above 0.5, on features binned beforehand (``binned.py``: fitting
time, not the model, is what that changes).

With ``context`` (default) a second, stacked stage re-scores every box from its own cues and
what the rest of the pool says about it (``context.py``: the scores of its parents, children,
near-duplicates and rivals). Its training scores must look like the test ones, so the first
stage is cross-fitted: the training images are split into ``parts`` (the YAML's 4; 2, halves,
in models configured before the option), one model is fitted without each part and scores
that part's pools; at test time the first-stage score is the mean of the ``parts`` models.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import cv2
import numpy as np
from joblib import Parallel, delayed, effective_n_jobs
from threadpoolctl import threadpool_limits

from furniseg.core.errors import ConfigError
from furniseg.core.geometry import box_iou
from furniseg.core.interfaces import Objectness
from furniseg.core.pipeline import image_seed
from furniseg.core.registry import OBJECTNESS
from furniseg.core.types import EdgeMap, Front
from furniseg.ops.handles import depth_handle_cues, rgb_handle_cues
from furniseg.plugins.objectness.binned import BinnedBoosting
from furniseg.plugins.objectness.context import context_cues
from furniseg.plugins.objectness.cues import (
    depth_recess,
    depth_steps,
    edge_cues,
    geometry,
    map_cues,
)


def features(
    front: Front,
    boxes: np.ndarray,
    use_depth: bool,
    valleys: bool = True,
    steps: bool = False,
    handles: bool = False,
    recess: bool = False,
    shape: str = "full",
) -> np.ndarray:
    """(N, F): image cues, depth cues when ``use_depth`` (missing readings filled with the
    front's median, so they add no edges), shape relative to the front; ``valleys`` adds
    the signed thin-valley cues to the gradient ones, ``steps`` (with depth) the signed
    depth steps at the sides (``cues.depth_steps``), ``handles`` the handle layout inside
    the box (the weighting's unlearned handle detectors: a fragment or merge holds its
    handles off where an element's sit), ``recess`` (with depth) how far behind its nearest
    surroundings the rest of them and its surface lie (``cues.depth_recess``); ``shape``
    which shape cues (``cues.geometry``: ``full``, ``scale_free`` without the box's size,
    ``none``)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    feats = [map_cues(front.gray, boxes, -1.0 if valleys else 0.0)]  # gaps: dark
    if use_depth:
        d = np.asarray(front.depth, dtype=np.float32).copy()
        valid = d > 0
        d[~valid] = float(np.median(d[valid])) if valid.any() else 0.0
        feats.append(map_cues(d, boxes, 1.0 if valleys else 0.0))  # farther
        if steps:
            feats.append(depth_steps(d, boxes))
        if recess:
            feats.append(depth_recess(front.depth, boxes))
        if handles:
            feats.append(depth_handle_cues(front.depth, boxes))
    if handles:
        feats.append(rgb_handle_cues(front.gray, boxes))
    feats.append(geometry(boxes, (front.height, front.width), shape))
    return np.concatenate(feats, axis=1)


# boxes, features, labels (1: an element, 0: not), real pool size
Pool = tuple[np.ndarray, np.ndarray, np.ndarray, int]


def jittered(front: Front, rng: np.random.Generator) -> Front:
    """A photometric copy of a training front, as another camera, light or sensor would see
    it: contrast ×0.6–1.4, brightness ±30, gamma 0.7–1.4, blur σ 0–1.5 px, noise σ 0–8
    grey levels and, with depth, noise σ 0–5 mm and 0–10 % dropouts. The boxes do not move,
    so the pool and its labels stay those of the original."""
    img = front.rgb.astype(np.float32)
    sigma = rng.uniform(0.0, 1.5)
    if sigma > 0.3:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    mean = float(img.mean())
    img = (img - mean) * rng.uniform(0.6, 1.4) + mean + rng.uniform(-30.0, 30.0)
    img = 255.0 * (np.clip(img, 0.0, 255.0) / 255.0) ** rng.uniform(0.7, 1.4)
    img = img + rng.normal(0.0, rng.uniform(0.0, 8.0), img.shape)
    rgb = np.clip(np.round(img), 0, 255).astype(np.uint8)
    depth = front.depth
    if depth is not None:
        d = depth + rng.normal(0.0, rng.uniform(0.0, 0.005), depth.shape).astype(np.float32)
        d[(depth <= 0) | (rng.random(depth.shape) < rng.uniform(0.0, 0.1))] = 0.0
        depth = np.maximum(d, 0.0).astype(np.float32)
    return Front(front.sample_id, rgb, depth, front.H, front.gt_boxes, front.gt_labels)


def iou_to_truth(boxes: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(N,) the best IoU of each box with a true box (0 without true boxes)."""
    if not len(gt) or not len(boxes):
        return np.zeros(len(boxes))
    return box_iou(boxes, gt).max(axis=1)


@OBJECTNESS.register("learned")
class LearnedObjectness(Objectness):
    """P(element | proposal) from a boosted-tree classifier over border and crossing cues.

    ``fit_images`` training fronts (evenly spaced; None: all of them) give the pools; ``iou``
    makes a proposal positive; ``max_rows`` caps the training rows (random subsample); ``iterations``,
    ``learning_rate`` and ``leaves`` are the ensemble's size, ``min_leaf`` (rows per leaf)
    and ``l2`` its regularisation; ``seed`` fixes it; ``valleys`` switches the signed
    thin-valley cues (off: gradient cues only, for the ablation); ``context`` the stacked
    second stage over the pool's relations (off: one stage), ``rounds`` how many context
    stages (2: a third stage re-reads the pool's relations from the second's scores),
    ``repeats`` adds each box's repeats (same-size aligned neighbours, ``context.py``) to
    the context stages' cues; ``steps`` adds the signed depth steps at the sides (with
    depth), ``recess`` (with depth) how far behind the nearest of its surroundings the
    others and the box itself lie (``cues.depth_recess``), ``shape`` the shape cues (``full``: also the box's size relative to the front;
    ``scale_free``: log aspect and border distance only, so that no size the training fronts
    favour is learned), ``handles`` the handle layout inside the box (``ops.handles``);
    ``parts`` how many parts the stack's cross-fitting splits the images into (each
    first-stage model learns from all but one part: 2 = halves; at most one part per
    training image); ``copies`` adds that many photometric copies of every training front
    (``jittered``: same boxes and labels, new cue values); ``edge_cues`` adds border and
    crossing cues read from the edge stage's map (``cues.edge_cues``), trained on pools the
    pipeline builds with held-out edge stages (``propose.pools(..., held_out=True)``), so
    that the training fronts' edge maps are as trustworthy as a new front's; ``n_jobs`` (the run's, passed in by the pipeline) fits two of the stack's
    first-stage models at once. Untrained (or trained without both classes), the score is 1
    for every box: no opinion."""

    def __init__(
        self,
        use_depth: bool = False,
        fit_images: int | None = None,
        iou: float = 0.75,
        max_rows: int = 40000,
        iterations: int = 300,
        learning_rate: float = 0.1,
        leaves: int = 63,
        min_leaf: int = 20,
        l2: float = 0.0,
        valleys: bool = True,
        context: bool = True,
        repeats: bool = False,
        rounds: int = 1,
        steps: bool = False,
        handles: bool = True,
        copies: int = 0,
        edge_cues: bool = True,
        recess: bool = True,
        shape: Literal["full", "scale_free", "none"] = "full",
        parts: int = 4,
        seed: int = 0,
        n_jobs: int = 1,
    ) -> None:
        self.use_depth = use_depth
        self.fit_images = fit_images
        self.iou = iou
        self.max_rows = max_rows
        self.iterations = iterations
        self.learning_rate = learning_rate
        self.leaves = leaves
        self.min_leaf = min_leaf
        self.l2 = l2
        self.valleys = valleys
        self.context = context
        self.repeats = repeats
        self.rounds = rounds
        self.steps = steps
        self.handles = handles
        self.copies = copies
        self.edge_cues = edge_cues
        self.recess = recess
        self.shape = shape
        self.parts = parts
        self.seed = seed
        self.n_jobs = n_jobs
        # fitted ensembles
        self.first_: list[BinnedBoosting] = []
        self.middle_: list[list[BinnedBoosting]] = []
        self.second_: BinnedBoosting | None = None

    @property
    def held_out_edges(self) -> bool:
        return self.edge_cues

    def fit_pools(
        self, fronts: Sequence[Front], propose: Callable[[Front], tuple[EdgeMap, np.ndarray]]
    ) -> LearnedObjectness:
        if self.fit_images is not None and self.fit_images < 1:
            raise ConfigError(
                f"objectness.fit_images: expected null (all) or >= 1, got {self.fit_images}"
            )
        if self.rounds < 1:
            raise ConfigError(f"objectness.rounds: expected >= 1, got {self.rounds}")
        if self.parts < 2:
            raise ConfigError(f"objectness.parts: expected >= 2, got {self.parts}")
        self.first_, self.middle_, self.second_ = [], [], None
        fronts = [f for f in fronts if len(f.gt_boxes)]
        if not fronts:
            return self
        n_fit = len(fronts) if self.fit_images is None else min(self.fit_images, len(fronts))
        pick = np.unique(np.linspace(0, len(fronts) - 1, n_fit))
        picked = [fronts[i] for i in pick.astype(int)]
        # per training image: its pool, then its photometric copies' (kept together, so the
        # stack's parts never score an image with a model that saw a copy of it); the
        # pipeline's propose reads them in its n_jobs workers, a plain callable one by one
        many = getattr(propose, "pools", None)
        if many is not None:
            groups: list[list[Pool]] = many(picked, self._rows, held_out=self.edge_cues)
        else:
            groups = [self._rows(f, *propose(f)) for f in picked]
        if self.context and len(groups) >= 2 and self._fit_stacked(groups):
            return self
        # one stage: asked for, or the stack could not learn (a part, or the real pools
        # alone, without both classes -- e.g. no proposal matching any element)
        pools = [p for g in groups for p in g]
        clf = self._fit([p[1] for p in pools], [p[2] for p in pools], self.max_rows)
        self.first_ = [clf] if clf is not None else []
        return self

    def _rows(self, front: Front, edges: EdgeMap | None, boxes: np.ndarray) -> list[Pool]:
        """The training pools of one front: its proposals and true boxes (1: IoU above
        ``iou`` with a true box, 0: the rest; the features of
        every box, as the context stage reads the whole pool) on the front and on its
        ``copies`` photometric copies (drawn from a per-image seed: the same copies in any
        worker and order; the edge cues are the front's own for every copy)."""
        gt = np.asarray(front.gt_boxes, dtype=np.float64).reshape(-1, 4)
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        n_pool = len(boxes)
        boxes = np.concatenate([boxes, gt])
        best = iou_to_truth(boxes, gt)
        y = (best > self.iou).astype(np.int8)
        rng = np.random.default_rng(image_seed(self.seed, front.sample_id))
        views = [front] + [jittered(front, rng) for _ in range(self.copies)]
        return [(boxes, self._features(v, edges, boxes), y, n_pool) for v in views]

    def _features(self, front: Front, edges: EdgeMap | None, boxes: np.ndarray) -> np.ndarray:
        x = features(
            front,
            boxes,
            self.use_depth,
            self.valleys,
            self.steps,
            self.handles,
            self.recess,
            self.shape,
        )
        if not self.edge_cues:
            return x
        if edges is None:
            raise ConfigError("objectness.edge_cues: needs the edge map (got none)")
        return np.c_[x, edge_cues(edges, boxes)]

    def _fit_stacked(self, groups: Sequence[Sequence[Pool]]) -> bool:
        """Every stage on (boxes, features, positives, real pool size) per pool, the pools
        grouped by training image; False when a stage lacks one class.

        Stage 0 reads the per-box cues; each later stage the cues plus ``context_cues`` of
        the previous stage's scores. A stage whose scores feed another is cross-fitted: the
        images are split into ``parts`` (every ``parts``-th image), one model is fitted
        without each part and scores that part's pools, so that the next stage trains on
        scores that look like test scores (at test time a box's score is the mean of the
        ``parts`` models; fewer parts when there are fewer training images, at least 2); the
        last stage is fitted once, on all pools."""
        k = min(self.parts, len(groups))
        split = [[p for g in groups[j::k] for p in g] for j in range(k)]
        # stage 0 also learns from the true boxes appended to each pool; the later stages
        # from the real pools only (the true boxes would be near-duplicates no test pool has)
        inputs = [[(x, y) for _, x, y, _ in part] for part in split]
        rows = self.max_rows * (k - 1) // k  # each model sees (k - 1) / k of the images
        stacks: list[list[BinnedBoosting]] = []
        for _ in range(self.rounds):
            # model j's rows: every part's but part j's
            rests = [
                [xy for i, part in enumerate(inputs) if i != j for xy in part] for j in range(k)
            ]
            jobs = [([x for x, _ in rest], [y for _, y in rest], rows) for rest in rests]
            models = self._fit_each(jobs, min(k, 2))
            if any(c is None for c in models):
                return False
            stacks.append(models)
            # each part's pools scored by the model that never saw them: honest scores
            inputs = [
                [
                    (
                        np.c_[x[:n], context_cues(boxes[:n], _proba(model, xin[:n]), self.repeats)],
                        y[:n],
                    )
                    for (boxes, x, y, n), (xin, _) in zip(part, done, strict=True)
                ]
                for part, done, model in zip(split, inputs, models, strict=True)
            ]
        last = self._fit(
            [x for h in inputs for x, _ in h], [y for h in inputs for _, y in h], self.max_rows
        )
        if last is None:
            return False
        self.first_, self.middle_, self.second_ = stacks[0], stacks[1:], last
        return True

    def _fit_each(
        self, jobs: Sequence[tuple[Sequence[np.ndarray], Sequence[np.ndarray], int]], workers: int
    ) -> list[BinnedBoosting | None]:
        """``_fit(*job)`` of every job: with ``n_jobs`` > 1 in up to ``workers`` worker
        processes (the fits are independent; threads measured 3x slower per fit: the
        boosting loop holds the GIL between its compiled parts), else one after another."""
        if effective_n_jobs(self.n_jobs) > 1:
            return Parallel(n_jobs=workers)(delayed(self._fit)(*j) for j in jobs)
        return [self._fit(*j) for j in jobs]

    def _fit(
        self, xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], rows: int
    ) -> BinnedBoosting | None:
        """One boosted ensemble on at most ``rows`` random rows; None without both classes."""
        x, y = np.concatenate(xs), np.concatenate(ys).astype(np.int64)
        if len(np.unique(y)) < 2:
            return None
        if len(y) > rows:
            keep = np.random.default_rng(self.seed).choice(len(y), rows, replace=False)
            x, y = x[keep], y[keep]
        # balanced HGB on features binned beforehand (binned.py: scikit-learn's own binning
        # of class-weighted rows cost more than the boosting)
        clf = BinnedBoosting(
            max_iter=self.iterations,
            learning_rate=self.learning_rate,
            max_leaf_nodes=self.leaves,
            min_samples_leaf=self.min_leaf,
            l2_regularization=self.l2,
            early_stopping=False,
            random_state=self.seed,
        )
        # one thread: OpenMP workers spin on a shared, busy machine (50x slower predictions
        # measured at load 7 on 2 cores with `benchmarks/bench_boosting.py --rows
        # 40000 --features 100 --threads 2`: two threads fit 1.6x faster on a quiet machine,
        # 3.3x slower beside a 2-core job),
        # and the runner parallelises over images and the stack's halves instead
        with threadpool_limits(1):
            return clf.fit(x, y)

    def score(self, front: Front, edges: EdgeMap, boxes: np.ndarray) -> np.ndarray:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if not self.first_ or not len(boxes):
            return np.ones(len(boxes))
        x = self._features(front, edges, boxes)
        s = np.mean([_proba(c, x) for c in self.first_], axis=0)
        if self.second_ is None:
            return s
        for pair in self.middle_:  # empty for one context stage
            s = np.mean(
                [_proba(c, np.c_[x, context_cues(boxes, s, self.repeats)]) for c in pair], axis=0
            )
        return _proba(self.second_, np.c_[x, context_cues(boxes, s, self.repeats)])


def _proba(clf: BinnedBoosting, x: np.ndarray) -> np.ndarray:
    with threadpool_limits(1):
        return clf.predict_proba(x)[:, 1]
