"""BinnedBoosting: the class-balanced HGB on features binned beforehand."""

from __future__ import annotations

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import roc_auc_score

from furniseg.plugins.objectness.binned import (
    MAX_BINS,
    BinnedBoosting,
    balanced_weights,
    bin_thresholds,
    to_bins,
)


def data(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 6))
    x[:, 3] = np.round(x[:, 3])  # a feature with few distinct values
    x[:, 4] = rng.exponential(size=n)
    y = x[:, 0] + 0.7 * x[:, 1] * x[:, 2] + 0.3 * x[:, 3] + rng.normal(size=n) > 1.6
    return x, y.astype(np.int64)


def test_balanced_weights_match_class_weight_balanced():
    y = np.array([0, 0, 0, 1])
    w = balanced_weights(y)
    assert np.allclose(w, [4 / 6, 4 / 6, 4 / 6, 2.0])
    assert np.isclose(w[y == 0].sum(), w[y == 1].sum())


def test_thresholds_are_weighted_quantiles_and_distinct_midpoints():
    x, y = data(5000)
    w = balanced_weights(y)
    t = bin_thresholds(x, w)
    # few distinct values: the midpoints between them, as HGB bins such a feature itself
    values = np.unique(x[:, 3])
    assert np.allclose(t[3], 0.5 * (values[1:] + values[:-1]))
    for j in (0, 1, 4):
        assert len(t[j]) == MAX_BINS - 1 and np.all(np.diff(t[j]) > 0)
        # each bin holds ~1/255 of the weight (not of the rows): weighted quantiles
        b = to_bins(x, t)[:, j].astype(int)
        share = np.bincount(b, weights=w, minlength=MAX_BINS) / w.sum()
        assert share.max() < 1.3 / MAX_BINS
        # positives weigh more, so the bins where they are rare hold more rows
        rows = np.bincount(b, minlength=MAX_BINS) / len(b)
        assert rows.max() > 1.4 / MAX_BINS and rows.min() < 0.7 / MAX_BINS


def test_to_bins_follows_hgbs_rule_and_keeps_nans():
    t = [np.array([0.5, 1.5, 2.5])]
    x = np.array([[0.0], [0.5], [0.6], [2.5], [9.0], [np.nan]])
    b = to_bins(x, t)[:, 0]
    assert b[:5].tolist() == [0, 0, 1, 2, 3]  # x <= threshold goes left
    assert np.isnan(b[5])


def test_same_model_quality_as_hgb_with_class_weight():
    x, y = data(6000)
    xt, yt = data(4000, seed=1)
    p = {"max_iter": 60, "max_leaf_nodes": 15, "early_stopping": False, "random_state": 0}
    ref = HistGradientBoostingClassifier(class_weight="balanced", **p).fit(x, y)
    ours = BinnedBoosting(**p).fit(x, y)
    a, b = ref.predict_proba(xt)[:, 1], ours.predict_proba(xt)[:, 1]
    assert ours.n_features_in_ == 6 and ours.classes_.tolist() == [0, 1]
    assert abs(roc_auc_score(yt, a) - roc_auc_score(yt, b)) < 0.005
    assert np.corrcoef(a, b)[0, 1] > 0.99
    # the same balanced model: positives are the minority, both score them alike
    assert y.mean() < 0.3 and abs(b.mean() - a.mean()) < 0.02
    assert abs(b[yt == 1].mean() - a[yt == 1].mean()) < 0.02
