"""A class-balanced HistGradientBoosting classifier whose features are binned here first.

Recent scikit-learn (PR #29641; still in 1.9.1) bins sample-weighted training data -- and
``class_weight="balanced"`` is sample weights -- with one ``_weighted_percentile`` call per
threshold per feature, which on the objectness's 20,000-row fits costs about as much as the
300 boosting iterations themselves (``benchmarks/bench_boosting.py``: the fit takes 1.75-2x
as long; scikit-learn PR #34248 addresses it). HGB bins a feature with at most
``max_bins`` distinct values by the midpoints between them, without percentiles. So
:class:`BinnedBoosting` computes the same kind of bins itself -- the class-weighted
quantiles of each feature, vectorised over all features at once -- maps every row to its
bin index and hands HGB the bin indices; ``predict_proba`` maps new rows with the same
thresholds. The trees, the balanced loss and every other setting are HGB's own; the model
is the one HGB would fit on these bins.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.utils.class_weight import compute_sample_weight

MAX_BINS = 255  # HGB's default (and maximum) number of bins for non-missing values


def balanced_weights(y: np.ndarray) -> np.ndarray:
    """``class_weight="balanced"`` as sample weights (n / (n_classes x count of the class)),
    computed by scikit-learn's own helper, as HGB computes them."""
    return compute_sample_weight("balanced", y)


def bin_thresholds(x: np.ndarray, w: np.ndarray, max_bins: int = MAX_BINS) -> list[np.ndarray]:
    """Per column of ``x`` (n, F), the increasing thresholds of at most ``max_bins`` bins:
    the midpoints between its distinct values when there are at most ``max_bins`` of them,
    else its ``w``-weighted quantiles at 1/max_bins, ..., (max_bins-1)/max_bins (each the
    first value whose cumulative weight reaches the level; duplicates dropped). NaNs are
    left out (HGB keeps a bin of its own for them)."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, axis=0, kind="stable")
    xs = np.take_along_axis(x, order, axis=0)
    cw = np.cumsum(w[order], axis=0)
    levels = np.arange(1, max_bins) / max_bins
    out = []
    for j in range(x.shape[1]):
        col, c = xs[:, j], cw[:, j]
        finite = ~np.isnan(col)  # NaNs sort last
        col, c = col[finite], c[finite]
        if not len(col):
            out.append(np.zeros(0))
            continue
        distinct = np.r_[True, col[1:] != col[:-1]]
        values = col[distinct]
        if len(values) <= max_bins:
            out.append(0.5 * (values[1:] + values[:-1]))
            continue
        idx = np.searchsorted(c, levels * c[-1], side="left")
        out.append(np.unique(col[np.minimum(idx, len(col) - 1)]))
    return out


def to_bins(x: np.ndarray, thresholds: list[np.ndarray]) -> np.ndarray:
    """(n, F) float32 bin indices: a value goes to the first bin whose threshold it does
    not exceed (HGB's own rule: x <= threshold goes left); NaN stays NaN."""
    x = np.asarray(x)
    out = np.empty(x.shape, dtype=np.float32)
    for j, t in enumerate(thresholds):
        out[:, j] = np.searchsorted(t, x[:, j], side="left")
    nan = np.isnan(x)
    if nan.any():
        out[nan] = np.nan
    return out


class BinnedBoosting:
    """``HistGradientBoostingClassifier(class_weight="balanced", **params)`` fitted on
    features binned by :func:`bin_thresholds` (see module doc). ``fit`` / ``predict_proba``
    as the classifier's; ``model_`` is the fitted HGB, ``thresholds_`` the bins."""

    def __init__(self, **params: Any) -> None:
        self.params = params

    def fit(self, x: np.ndarray, y: np.ndarray) -> BinnedBoosting:
        y = np.asarray(y)
        self.thresholds_ = bin_thresholds(x, balanced_weights(y))
        self.model_ = HistGradientBoostingClassifier(class_weight="balanced", **self.params)
        self.model_.fit(to_bins(x, self.thresholds_), y)
        return self

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        return self.model_.predict_proba(to_bins(x, self.thresholds_))

    @property
    def classes_(self) -> np.ndarray:
        return self.model_.classes_

    @property
    def n_features_in_(self) -> int:
        return self.model_.n_features_in_
