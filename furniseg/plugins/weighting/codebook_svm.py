"""``weighting=codebook_svm``: the paper's rectangle weighting (§3.1.2, Eq. 1–2).

    log p(l | r, I) = a · log p(I | r, l) + b · log p(r | l) + c · log p(l) + const

* appearance likelihood p(I | r, l) from the residual error_l = ‖x − C_l π‖ / √D of
  Eq. 2's constrained codebook fit of the rectangle's M×M gradient patch x: either the
  release's exp(−error_l / τ) (``calibrate: false``) or, by default, error_l calibrated
  on held-out residuals together with cheap region cues (see ``appearance``);
* shape prior p(r | l): probabilistic SVM on relative size and aspect, plus depth cues
  (with ``handles`` also where protruding handles sit in the rectangle);
* label prior p(l): training label frequencies.

The product assumes the factors independent, which they are not quite (a short wide
patch has both a drawer-like shape and a drawer-like gradient layout), so the exponents
a, b, c are learnt on held-out factor outputs (``learn_exponents``, see ``pooling``);
without it a = ``temper``, b = c = 1 (1.5 balanced door and drawer best on the built-in
data before the handle cue). Each factor can be switched off for ablations; a
switched-off factor is reported as uniform and never computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from furniseg.core.interfaces import WeightingModel
from furniseg.core.registry import WEIGHTING
from furniseg.core.types import N_LABELS, Front, WeightedPool
from furniseg.plugins.weighting.appearance import AppearanceModel
from furniseg.plugins.weighting.features import shape_features
from furniseg.plugins.weighting.pooling import image_folds, learn_exponents
from furniseg.plugins.weighting.shape_prior import (
    ShapePrior,
    label_prior,
    normalise_log,
    training_set,
)

_APPEARANCE_PARAMS = (
    "patch_size",
    "channels",
    "words",
    "sigma",
    "border",
    "flip",
    "sum_to_one",
    "restarts",
    "iterations",
    "max_patches",
    "tau",
    "calibrate",
    "cues",
    "handles",
    "inner_folds",
    "seed",
)


@WEIGHTING.register("codebook_svm")
class CodebookSVMWeighting(WeightingModel):
    """Appearance codebooks × probabilistic-SVM shape prior × label prior (Eq. 1).

    ``patch_size`` M, ``words`` J per class (door, drawer, shelf), ``sigma`` Gaussian
    smoothing and ``border`` masked ring (both in patch pixels), ``flip`` adds mirrored
    training patches, ``sum_to_one`` Σπ = 1 (paper) or Σπ ≤ 1 (release), ``restarts`` /
    ``iterations`` of codebook learning, ``max_patches`` per class (subsampled above),
    ``tau`` appearance temperature without calibration, ``calibrate`` / ``cues`` /
    ``inner_folds`` the appearance calibration (``appearance.AppearanceModel``),
    ``channels`` gradient magnitude (paper) or |∂x|, |∂y| apart, ``handles`` the handle
    cue (``handles``: where compact blobs sit in the rectangle, in the appearance
    calibration; with depth also where protrusions sit, in the shape prior, beside the
    paper's other depth features; ``grips`` also handles cut into the front), ``context``
    the layout context of the shape prior (``context``: do straight edges of the image
    repeat the rectangle one height above or below, one width beside it, where it sits
    in the front), ``temper`` the exponent
    of the appearance factor, ``svm_c`` the shape SVM's C. (Whether a rectangle is
    an element at all is the ``objectness`` stage's question, not this model's.)"""

    def __init__(
        self,
        use_depth: bool = False,
        appearance: bool = True,
        shape: bool = True,
        prior: bool = True,
        patch_size: int = 32,
        channels: Literal["magnitude", "oriented"] = "oriented",
        words: tuple[int, ...] = (4, 4, 2),
        sigma: float = 1.3,
        border: int = 3,
        flip: bool = True,
        sum_to_one: bool = True,
        restarts: int = 3,
        iterations: int = 100,
        max_patches: int = 3000,
        tau: float = 0.05,
        calibrate: bool = True,
        cues: bool = True,
        handles: bool = True,
        context: bool = True,
        grips: bool = True,
        inner_folds: int = 3,
        temper: float = 1.5,
        learn_exponents: bool = True,
        svm_c: float = 3.0,
        seed: int = 0,
    ) -> None:
        self.use_depth = use_depth
        self.appearance = appearance
        self.shape = shape
        self.prior = prior
        self.patch_size = patch_size
        self.channels = channels
        self.words = words
        self.sigma = sigma
        self.border = border
        self.flip = flip
        self.sum_to_one = sum_to_one
        self.restarts = restarts
        self.iterations = iterations
        self.max_patches = max_patches
        self.tau = tau
        self.calibrate = calibrate
        self.cues = cues
        self.handles = handles
        self.context = context
        self.grips = grips
        self.inner_folds = inner_folds
        self.temper = temper
        self.learn_exponents = learn_exponents
        self.svm_c = svm_c
        self.seed = seed

    # -- Eq. 1 -----------------------------------------------------------------------
    def fit(self, fronts: Sequence[Front]) -> CodebookSVMWeighting:
        fronts = list(fronts)
        y = [np.asarray(f.gt_labels, dtype=np.int64) for f in fronts]
        self.label_prior_ = label_prior(np.concatenate(y) if y else np.zeros(0, dtype=np.int64))
        self.shape_ = None
        self.shape_context_ = bool(self.context)  # what the SVM was trained on
        self.shape_grips_ = bool(self.grips)
        if self.shape:
            per_front, x, ys = training_set(
                fronts, self.use_depth, self.handles, self.context, self.grips
            )
            self.shape_ = ShapePrior(C=self.svm_c).fit(x, ys)
        self.appearance_ = None
        if self.appearance:
            params = {k: getattr(self, k) for k in _APPEARANCE_PARAMS}
            self.appearance_ = AppearanceModel(**params).fit(fronts)
        self.exponents_ = np.array([self.temper, 1.0, 1.0])
        held_app = getattr(self.appearance_, "held_out_log", None)
        if self.learn_exponents and self.shape and held_app is not None:
            groups = np.concatenate([np.full(len(f), i) for i, f in enumerate(per_front)])
            held_shape = np.zeros((len(ys), N_LABELS))
            for tr, te in image_folds(groups, int(self.inner_folds), self.seed):
                held_shape[te] = ShapePrior(C=self.svm_c).fit(x[tr], ys[tr]).predict(x[te])
            logs = [held_app, np.log(held_shape)]
            if self.prior:  # the prior's weight too: its full weight favours the common label
                logs.append(np.broadcast_to(np.log(self.label_prior_), held_shape.shape))
            self.exponents_ = np.ones(3)
            self.exponents_[: len(logs)] = learn_exponents(logs, ys, np.zeros(N_LABELS))
        if self.appearance_ is not None:
            self.appearance_.held_out_log = None  # only needed here; keep saved state small
        return self

    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        n, size = len(boxes), (front.height, front.width)
        if not hasattr(self, "label_prior_"):
            raise RuntimeError("codebook_svm: weigh() before fit()")
        # a model saved before the exponents were learnt multiplies as it did then
        exps = getattr(self, "exponents_", np.array([self.temper, 1.0, 1.0]))
        uniform = np.full((n, N_LABELS), 1.0 / N_LABELS)
        logp = np.zeros((n, N_LABELS))
        factors = {"appearance": uniform, "shape": uniform, "prior": uniform}
        if self.appearance and n:
            log_app = self.appearance_.log_likelihood(front, boxes)
            factors["appearance"] = normalise_log(log_app)
            logp += exps[0] * log_app
        if self.shape and n:
            depth = front.depth if self.use_depth else None
            # a model saved before the context cue was trained without it
            gray = front.gray if getattr(self, "shape_context_", False) else None
            grips = getattr(self, "shape_grips_", False)  # likewise before the grip cue
            x = shape_features(boxes, size, depth, self.handles, gray, grips)
            factors["shape"] = self.shape_.predict(x)
            logp += exps[1] * np.log(factors["shape"])
        if self.prior:
            factors["prior"] = np.broadcast_to(self.label_prior_, (n, N_LABELS)).copy()
            logp += exps[2] * np.log(self.label_prior_)
        return WeightedPool(
            boxes=boxes, probs=normalise_log(logp), front_size=size, factors=factors
        )
