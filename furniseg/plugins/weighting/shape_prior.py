"""Shape prior p(r | l) as a probabilistic SVM, and the label prior p(l) (paper Eq. 1).

The SVM is trained with balanced class weights, so its calibrated output approximates
p(l | r) under a uniform label prior, i.e. p(r | l) normalised over l; the label prior is
then multiplied in separately (and can be switched off on its own for ablations).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import StratifiedKFold, cross_val_predict
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from furniseg.core.types import N_LABELS, Front
from furniseg.ops.handles import HANDLE_FEATURES
from furniseg.plugins.weighting.context import CONTEXT_FEATURES
from furniseg.plugins.weighting.features import shape_features

EPS = 1e-4


def label_prior(labels: np.ndarray, smoothing: float = 1.0) -> np.ndarray:
    """Label frequencies with add-``smoothing`` counts, so an unseen label is not impossible."""
    counts = np.bincount(np.asarray(labels, dtype=int), minlength=N_LABELS)[:N_LABELS]
    p = counts.astype(np.float64) + smoothing
    return p / p.sum()


def training_set(
    fronts: Sequence[Front],
    use_depth: bool,
    handles: bool = False,
    context: bool = False,
    grips: bool = False,
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Shape features and labels of every ground-truth rectangle of ``fronts``."""
    feats, labels = [], []
    for f in fronts:
        if len(f.gt_boxes) == 0:
            continue
        depth = f.depth if use_depth else None
        gray = f.gray if context else None
        size = (f.height, f.width)
        feats.append(shape_features(f.gt_boxes, size, depth, handles, gray, grips))
        labels.append(np.asarray(f.gt_labels, dtype=int))
    n_feat = 4 + ((6 + (len(HANDLE_FEATURES) if handles else 0)) if use_depth else 0)
    n_feat += len(CONTEXT_FEATURES) if context else 0
    x = np.concatenate(feats) if feats else np.zeros((0, n_feat))
    y = np.concatenate(labels) if labels else np.zeros((0,), dtype=int)
    return feats, x, y


class ShapePrior:
    """Probabilistic SVM: an RBF SVM whose pairwise decision values are mapped to
    probabilities by a multinomial logistic calibration (Platt scaling generalised to
    three labels), fitted on 5-fold out-of-fold decision values.

    Both parts use balanced class weights, so the output is p(r | l) normalised over l
    rather than p(l | r); a degenerate training set gives uniform output."""

    def __init__(self, C: float = 3.0) -> None:
        self.C = C
        self.scaler_ = None
        self.svm_ = None
        self.calib_ = None
        self.classes_ = np.zeros((0,), dtype=int)

    def _svm(self) -> SVC:
        return SVC(
            C=self.C,
            kernel="rbf",
            gamma="scale",
            class_weight="balanced",
            decision_function_shape="ovo",
        )

    def fit(self, x: np.ndarray, y: np.ndarray) -> ShapePrior:
        self.classes_ = np.unique(y)
        counts = np.bincount(y, minlength=N_LABELS)
        self.svm_ = None
        if len(self.classes_) < 2 or counts[self.classes_].min() < 5:
            return self
        self.scaler_ = StandardScaler().fit(x)
        xs = self.scaler_.transform(x)
        cv = StratifiedKFold(n_splits=5, shuffle=True, random_state=0)
        oof = cross_val_predict(self._svm(), xs, y, cv=cv, method="decision_function")
        self.calib_ = LogisticRegression(C=10.0, class_weight="balanced", max_iter=1000)
        self.calib_.fit(oof.reshape(len(y), -1), y)
        self.svm_ = self._svm().fit(xs, y)
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(N, 3) p(r | l) normalised over labels; a label absent in training gets EPS."""
        n = x.shape[0]
        out = np.full((n, N_LABELS), EPS)
        if self.svm_ is None:
            out[:] = 1.0
            if len(self.classes_):
                out[:, [c for c in range(N_LABELS) if c not in self.classes_]] = EPS
        elif n:
            dec = self.svm_.decision_function(self.scaler_.transform(x)).reshape(n, -1)
            out[:, self.calib_.classes_] = np.maximum(self.calib_.predict_proba(dec), EPS)
        return out / out.sum(axis=1, keepdims=True)


def normalise_log(logp: np.ndarray) -> np.ndarray:
    """Rows of log-scores -> probabilities summing to one (stable softmax)."""
    if logp.shape[0] == 0:
        return np.zeros((0, N_LABELS))
    z = logp - logp.max(axis=1, keepdims=True)
    p = np.exp(z)
    return p / p.sum(axis=1, keepdims=True)
