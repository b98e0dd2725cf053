"""``objectness=learned``: a classifier of "is this proposal one whole element", trained on
the real proposal pools of the training images.

p(l | r, I) (Eq. 1) is normalised over the three labels, so it says which label fits a
rectangle best, never whether the rectangle is an element at all: a third of a door is
"door" with the same confidence as the door. On real pools that is the selection's main
error (fragments and merges of elements, see docs/selection.md). This stage supplies the
missing factor P(r is an element | I), multiplied into the entry weights.

Training data are exactly the confusions selection meets: the fitted edge, line, proposal
and augmentation stages are run on up to ``fit_images`` training fronts; a proposal is
positive when its IoU with a true element exceeds ``iou`` (the evaluation's criterion),
and the true boxes are added as positives. The features are renderer-independent cues
(``cues.py``: border support, coverage and interior crossing lines of the image's
gradients and thin dark lines and, with depth, of the depth map's gradients and recesses,
plus the box's shape relative to the front), deliberately not the learned edge map: on its own training images the edge forest is overconfident, so a cue
read from it would be trusted more than it deserves on new images. The classifier is a
gradient-boosted tree ensemble (scikit-learn's HistGradientBoosting), balanced so that a
typical element scores above 0.5.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from threadpoolctl import threadpool_limits

from furniseg.core.errors import ConfigError
from furniseg.core.geometry import box_iou
from furniseg.core.interfaces import Objectness
from furniseg.core.registry import OBJECTNESS
from furniseg.core.types import EdgeMap, Front
from furniseg.plugins.objectness.cues import geometry, map_cues


def features(front: Front, boxes: np.ndarray, use_depth: bool, valleys: bool = True) -> np.ndarray:
    """(N, F): image cues, depth cues when ``use_depth`` (missing readings filled with the
    front's median, so they add no edges), shape relative to the front; ``valleys`` adds
    the signed thin-valley cues to the gradient ones."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    feats = [map_cues(front.gray, boxes, valley_sign=-1.0 if valleys else 0.0)]  # gaps: dark
    if use_depth:
        d = np.asarray(front.depth, dtype=np.float32).copy()
        valid = d > 0
        d[~valid] = float(np.median(d[valid])) if valid.any() else 0.0
        feats.append(map_cues(d, boxes, valley_sign=1.0 if valleys else 0.0))  # farther
    feats.append(geometry(boxes, (front.height, front.width)))
    return np.concatenate(feats, axis=1)


def iou_to_truth(boxes: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(N,) the best IoU of each box with a true box (0 without true boxes)."""
    if not len(gt) or not len(boxes):
        return np.zeros(len(boxes))
    return box_iou(boxes, gt).max(axis=1)


@OBJECTNESS.register("learned")
class LearnedObjectness(Objectness):
    """P(element | proposal) from a boosted-tree classifier over border and crossing cues.

    ``fit_images`` training fronts (evenly spaced) give the pools; ``iou`` makes a proposal
    positive; ``max_rows`` caps the training rows (random subsample); ``iterations``,
    ``learning_rate`` and ``leaves`` are the ensemble's size; ``seed`` fixes it; ``valleys``
    switches the signed thin-valley cues (off: gradient cues only, for the ablation). Untrained
    (or trained without both classes), the score is 1 for every box: no opinion."""

    def __init__(
        self,
        use_depth: bool = False,
        fit_images: int = 80,
        iou: float = 0.65,
        max_rows: int = 60000,
        iterations: int = 300,
        learning_rate: float = 0.1,
        leaves: int = 63,
        valleys: bool = True,
        seed: int = 0,
    ) -> None:
        self.use_depth = use_depth
        self.fit_images = fit_images
        self.iou = iou
        self.max_rows = max_rows
        self.iterations = iterations
        self.learning_rate = learning_rate
        self.leaves = leaves
        self.valleys = valleys
        self.seed = seed
        self.clf_: HistGradientBoostingClassifier | None = None

    def fit_pools(
        self, fronts: Sequence[Front], propose: Callable[[Front], tuple[EdgeMap, np.ndarray]]
    ) -> LearnedObjectness:
        if self.fit_images < 1:
            raise ConfigError(f"objectness.fit_images: expected >= 1, got {self.fit_images}")
        self.clf_ = None
        fronts = [f for f in fronts if len(f.gt_boxes)]
        if not fronts:
            return self
        pick = np.unique(np.linspace(0, len(fronts) - 1, min(self.fit_images, len(fronts))))
        xs, ys = [], []
        for i in pick.astype(int):
            front = fronts[i]
            gt = np.asarray(front.gt_boxes, dtype=np.float64).reshape(-1, 4)
            _, boxes = propose(front)
            boxes = np.concatenate([np.asarray(boxes, dtype=np.float64).reshape(-1, 4), gt])
            xs.append(features(front, boxes, self.use_depth, self.valleys))
            ys.append(iou_to_truth(boxes, gt) > self.iou)
        x, y = np.concatenate(xs), np.concatenate(ys).astype(np.int64)
        if len(np.unique(y)) < 2:
            return self
        rng = np.random.default_rng(self.seed)
        if len(y) > self.max_rows:
            keep = rng.choice(len(y), self.max_rows, replace=False)
            x, y = x[keep], y[keep]
        # one thread: OpenMP workers spin on a shared, busy machine (50x slower predictions
        # measured at load 7 on 2 cores), and the runner parallelises over images instead
        clf = HistGradientBoostingClassifier(
            max_iter=self.iterations,
            learning_rate=self.learning_rate,
            max_leaf_nodes=self.leaves,
            class_weight="balanced",
            early_stopping=False,
            random_state=self.seed,
        )
        with threadpool_limits(1):
            self.clf_ = clf.fit(x, y)
        return self

    def score(self, front: Front, edges: EdgeMap, boxes: np.ndarray) -> np.ndarray:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if self.clf_ is None or not len(boxes):
            return np.ones(len(boxes))
        x = features(front, boxes, self.use_depth, self.valleys)
        with threadpool_limits(1):
            return self.clf_.predict_proba(x)[:, 1]
