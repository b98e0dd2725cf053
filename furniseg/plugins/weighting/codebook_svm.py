"""``weighting=codebook_svm``: the paper's rectangle weighting (§3.1.2, Eq. 1–2).

    p(l | r, I) ∝ p(I | r, l)^[appearance] · p(r | l)^[shape] · p(l)^[prior]

* appearance likelihood p(I | r, l) = exp(−error_l / τ), error_l = ‖x − C_l π‖ / √D the
  residual of Eq. 2's constrained codebook fit of the rectangle's M×M gradient patch x;
* shape prior p(r | l): probabilistic SVM on relative size and aspect, plus depth cues;
* label prior p(l): training label frequencies.

τ is the tempering of the appearance factor: with unit-RMS patches, errors of the three
codebooks differ by a few hundredths, so the release's τ = 0.01 makes the appearance
factor nearly a hard vote that drowns the other two; τ is a YAML parameter (see the
README section for the measured choice). Each factor can be switched off for ablations;
a switched-off factor is reported as uniform and never computed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from furniseg.core.interfaces import WeightingModel
from furniseg.core.registry import WEIGHTING
from furniseg.core.types import N_LABELS, Front, WeightedPool
from furniseg.plugins.weighting.codebook import learn_codebook, simplex_fit
from furniseg.plugins.weighting.features import shape_features
from furniseg.plugins.weighting.patches import gradient_magnitude, gradient_patches
from furniseg.plugins.weighting.shape_prior import (
    ShapePrior,
    label_prior,
    normalise_log,
    training_set,
)


@WEIGHTING.register("codebook_svm")
class CodebookSVMWeighting(WeightingModel):
    """Appearance codebooks × probabilistic-SVM shape prior × label prior (Eq. 1).

    ``patch_size`` M, ``words`` J per class (door, drawer, shelf), ``sigma`` Gaussian
    smoothing and ``border`` masked ring (both in patch pixels), ``flip`` adds mirrored
    training patches, ``sum_to_one`` Σπ = 1 (paper) or Σπ ≤ 1 (release), ``restarts`` /
    ``iterations`` of codebook learning, ``max_patches`` per class (subsampled above),
    ``tau`` appearance temperature, ``svm_c`` the shape SVM's C."""

    def __init__(
        self,
        use_depth: bool = False,
        appearance: bool = True,
        shape: bool = True,
        prior: bool = True,
        patch_size: int = 32,
        words: tuple[int, ...] = (4, 4, 2),
        sigma: float = 1.3,
        border: int = 1,
        flip: bool = True,
        sum_to_one: bool = True,
        restarts: int = 3,
        iterations: int = 100,
        max_patches: int = 3000,
        tau: float = 0.05,
        svm_c: float = 3.0,
        seed: int = 0,
    ) -> None:
        self.use_depth = use_depth
        self.appearance = appearance
        self.shape = shape
        self.prior = prior
        self.patch_size = patch_size
        self.words = words
        self.sigma = sigma
        self.border = border
        self.flip = flip
        self.sum_to_one = sum_to_one
        self.restarts = restarts
        self.iterations = iterations
        self.max_patches = max_patches
        self.tau = tau
        self.svm_c = svm_c
        self.seed = seed

    # -- appearance ------------------------------------------------------------------
    def patches(self, front: Front, boxes: np.ndarray) -> np.ndarray:
        """Eq. 2's f_{r,I}: (N, M·M) unit-RMS gradient patches of the boxes."""
        grad = gradient_magnitude(front.gray)
        return gradient_patches(grad, boxes, self.patch_size, self.sigma, self.border)

    def _fit_codebooks(self, fronts: Sequence[Front]) -> None:
        m = self.patch_size
        per_class: list[list[np.ndarray]] = [[] for _ in range(N_LABELS)]
        for f in fronts:
            if len(f.gt_boxes) == 0:
                continue
            x = self.patches(f, f.gt_boxes)
            if self.flip:  # doors hinge either side: mirrored copies (release)
                x = np.concatenate([x, x.reshape(-1, m, m)[:, :, ::-1].reshape(len(x), -1)])
                labels = np.concatenate([f.gt_labels, f.gt_labels])
            else:
                labels = np.asarray(f.gt_labels)
            for lab in range(N_LABELS):
                per_class[lab].append(x[labels == lab])
        rng = np.random.default_rng(self.seed)
        books, present = [], []
        for lab in range(N_LABELS):
            x = np.concatenate(per_class[lab]) if per_class[lab] else np.zeros((0, m * m))
            if len(x) > self.max_patches:
                x = x[rng.choice(len(x), self.max_patches, replace=False)]
            j = int(self.words[lab]) if lab < len(self.words) else int(self.words[-1])
            c, _ = learn_codebook(
                x, j, self.sum_to_one, self.restarts, self.iterations, seed=self.seed + lab
            )
            books.append(c)
            present.append(len(x) > 0)
        self.codebooks_ = books
        self.codebook_present_ = np.asarray(present)

    def appearance_errors(self, x: np.ndarray) -> np.ndarray:
        """(N, 3) error_l = ‖x − C_l π*‖ / √D for every patch and class, vectorised."""
        d = x.shape[1]
        err = np.ones((len(x), N_LABELS))
        for lab, c in enumerate(self.codebooks_):
            if self.codebook_present_[lab]:
                _, resid = simplex_fit(x, c, self.sum_to_one)
                err[:, lab] = np.sqrt(resid / d)
        # a class never seen in training is explained worse than any seen one
        if len(x) and not self.codebook_present_.all() and self.codebook_present_.any():
            worst = err[:, self.codebook_present_].max(axis=1)
            err[:, ~self.codebook_present_] = worst[:, None] + 10 * self.tau
        return err

    # -- Eq. 1 -----------------------------------------------------------------------
    def fit(self, fronts: Sequence[Front]) -> CodebookSVMWeighting:
        fronts = list(fronts)
        y = [np.asarray(f.gt_labels, dtype=np.int64) for f in fronts]
        self.label_prior_ = label_prior(np.concatenate(y) if y else np.zeros(0, dtype=np.int64))
        self.shape_ = None
        if self.shape:
            _, x, ys = training_set(fronts, self.use_depth)
            self.shape_ = ShapePrior(C=self.svm_c).fit(x, ys)
        if self.appearance:
            self._fit_codebooks(fronts)
        return self

    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        n, size = len(boxes), (front.height, front.width)
        if not hasattr(self, "label_prior_"):
            raise RuntimeError("codebook_svm: weigh() before fit()")
        uniform = np.full((n, N_LABELS), 1.0 / N_LABELS)
        logp = np.zeros((n, N_LABELS))
        factors = {"appearance": uniform, "shape": uniform, "prior": uniform}
        if self.appearance and n:
            log_app = -self.appearance_errors(self.patches(front, boxes)) / self.tau
            factors["appearance"] = normalise_log(log_app)
            logp += log_app
        if self.shape and n:
            depth = front.depth if self.use_depth else None
            factors["shape"] = self.shape_.predict(shape_features(boxes, size, depth))
            logp += np.log(factors["shape"])
        if self.prior:
            factors["prior"] = np.broadcast_to(self.label_prior_, (n, N_LABELS)).copy()
            logp += np.log(self.label_prior_)
        return WeightedPool(
            boxes=boxes, probs=normalise_log(logp), front_size=size, factors=factors
        )
