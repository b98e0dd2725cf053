"""Small gradient-boosted tree models for per-element stages: fitted single-threaded, and
predicted by walking the flattened trees in a compiled loop (on the few rows of one front,
scikit-learn's OpenMP predictor spends milliseconds per call starting threads)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
from threadpoolctl import threadpool_limits


@njit(cache=True)
def _walk(
    x: np.ndarray,
    feature: np.ndarray,
    threshold: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    leaf: np.ndarray,
    value: np.ndarray,
    roots: np.ndarray,
    klass: np.ndarray,
    n_classes: int,
) -> np.ndarray:
    """Sum of the leaf values each row reaches, per class (rows x classes)."""
    out = np.zeros((x.shape[0], n_classes))
    for s in range(x.shape[0]):
        for t in range(roots.shape[0]):
            node = roots[t]
            while not leaf[node]:
                if x[s, feature[node]] <= threshold[node]:
                    node = left[node]
                else:
                    node = right[node]
            out[s, klass[t]] += value[node]
    return out


def flatten_boosting(model: HistGradientBoostingClassifier) -> dict[str, np.ndarray]:
    """The fitted trees of a gradient-boosting classifier as flat arrays for
    :func:`raw_predict` (no missing values or categorical features: the callers' features
    are finite numbers)."""
    nodes, roots, klass = [], [], []
    offset = 0
    for per_iter in model._predictors:
        for k, pred in enumerate(per_iter):
            nd = pred.nodes
            roots.append(offset)
            klass.append(k)
            nodes.append((nd, offset))
            offset += len(nd)
    feature = np.concatenate([nd["feature_idx"] for nd, _ in nodes]).astype(np.int64)
    threshold = np.concatenate([nd["num_threshold"] for nd, _ in nodes]).astype(np.float64)
    left = np.concatenate([nd["left"].astype(np.int64) + o for nd, o in nodes])
    right = np.concatenate([nd["right"].astype(np.int64) + o for nd, o in nodes])
    leaf = np.concatenate([nd["is_leaf"] for nd, _ in nodes]).astype(np.bool_)
    value = np.concatenate([nd["value"] for nd, _ in nodes]).astype(np.float64)
    base = np.asarray(model._baseline_prediction, dtype=np.float64).reshape(-1)
    return {
        "feature": feature,
        "threshold": threshold,
        "left": left,
        "right": right,
        "leaf": leaf,
        "value": value,
        "roots": np.asarray(roots, dtype=np.int64),
        "klass": np.asarray(klass, dtype=np.int64),
        "base": base,
    }


def raw_predict(flat: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """(S, K) raw scores of the flattened model (as ``_raw_predict``), single-threaded:
    on a small batch sklearn's OpenMP predictor spends far longer starting threads."""
    k = len(flat["base"])
    out = _walk(
        np.ascontiguousarray(x, dtype=np.float64),
        flat["feature"],
        flat["threshold"],
        flat["left"],
        flat["right"],
        flat["leaf"],
        flat["value"],
        flat["roots"],
        flat["klass"],
        k,
    )
    return out + flat["base"][None, :]


def fit_boosting(x: np.ndarray, y: np.ndarray, regressor: bool = False, **params: Any) -> Any:
    """A gradient-boosting classifier (or regressor) fitted single-threaded (on a shared
    machine OpenMP threads made it ten times slower)."""
    cls = HistGradientBoostingRegressor if regressor else HistGradientBoostingClassifier
    with threadpool_limits(1, user_api="openmp"):
        return cls(**params).fit(x, y)
