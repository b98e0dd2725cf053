"""``weighting=shape_only``: p(l | r) ∝ p(r | l) · p(l) without the appearance codebooks.

The framework's first weighting (issue 3, item 6) and an ablation of Eq. 1: the
probabilistic SVM shape prior (with depth cues when depth is on) times the label prior.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from furniseg.core.interfaces import WeightingModel
from furniseg.core.registry import WEIGHTING
from furniseg.core.types import N_LABELS, Front, WeightedPool
from furniseg.plugins.weighting.features import shape_features
from furniseg.plugins.weighting.shape_prior import (
    ShapePrior,
    label_prior,
    normalise_log,
    training_set,
)


@WEIGHTING.register("shape_only")
class ShapeOnlyWeighting(WeightingModel):
    """Shape prior (probabilistic SVM) × label prior (paper Eq. 1 without appearance).

    ``svm_c``: the SVM's C; ``prior``: multiply in the label prior p(l);
    ``use_depth``: add the depth cues (set by the ``depth`` group); ``handles``: with depth,
    also where protruding handles sit (``handles``), with ``grips`` also cut-in ones;
    ``context``: the layout context read from the image's straight edges (``context``)."""

    def __init__(
        self,
        use_depth: bool = False,
        prior: bool = True,
        svm_c: float = 3.0,
        handles: bool = True,
        context: bool = False,
        grips: bool = True,
    ) -> None:
        self.use_depth = use_depth
        self.prior = prior
        self.svm_c = svm_c
        self.handles = handles
        self.context = context
        self.grips = grips

    def fit(self, fronts: Sequence[Front]) -> ShapeOnlyWeighting:
        _, x, y = training_set(fronts, self.use_depth, self.handles, self.context, self.grips)
        self.shape_context_ = bool(self.context)
        self.shape_grips_ = bool(self.grips)
        self.shape_ = ShapePrior(C=self.svm_c).fit(x, y)
        self.label_prior_ = label_prior(y)
        return self

    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        size = (front.height, front.width)
        if not hasattr(self, "shape_"):
            self.fit([])  # untrained: uniform shape prior, uniform label prior
        depth = front.depth if self.use_depth else None
        gray = front.gray if getattr(self, "shape_context_", False) else None
        grips = getattr(self, "shape_grips_", False)  # a model saved before the grip cue
        x = shape_features(boxes, size, depth, self.handles, gray, grips)
        shape = self.shape_.predict(x)
        prior = np.broadcast_to(self.label_prior_, (len(boxes), N_LABELS)).copy()
        logp = np.log(shape) + (np.log(prior) if self.prior else 0.0)
        return WeightedPool(
            boxes=boxes,
            probs=normalise_log(logp),
            front_size=size,
            factors={"shape": shape, "prior": prior},
        )
