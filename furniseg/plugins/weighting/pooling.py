"""Exponents of the factors of Eq. 1, learnt on held-out factor outputs (log-linear pooling).

    log p(l | r, I) = a · log p(I | r, l) + b · log p(r | l) + c · log p(l) + const

The product of Eq. 1 assumes the factors independent given the label. They are not (a
short wide patch has both a drawer-like shape and a drawer-like gradient layout, and the
handle cue enters both), and how much each can be trusted changes with the cues it holds
(with depth the shape prior separates shelves alone). A fixed ``temper`` cannot serve
depth on and off alike, so ``a``, ``b`` and ``c`` are chosen to maximise the class-balanced
log-likelihood of the true labels on factor outputs the factors did not see in training
(image-grouped folds); balanced, because every label's accuracy counts alike, which a
full-weight label prior (c = 1) trades for the most common label. The product structure,
and each factor's switch, stay as they are.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp

from furniseg.core.types import N_LABELS


def image_folds(groups: np.ndarray, k: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(train, test) index pairs with every image's rectangles on one side."""
    images = np.unique(groups)
    fold_of = dict(
        zip(images, np.random.default_rng(seed).permutation(len(images)) % k, strict=True)
    )
    f = np.array([fold_of[g] for g in groups])
    return [(np.where(f != i)[0], np.where(f == i)[0]) for i in range(k) if (f == i).any()]


def learn_exponents(
    logs: list[np.ndarray],
    y: np.ndarray,
    log_prior: np.ndarray,
    bounds: tuple[float, float] = (0.0, 4.0),
    ridge: float = 1e-3,
) -> np.ndarray:
    """Exponents of the factors whose held-out log-probabilities are ``logs`` (each (N, 3)),
    maximising the class-balanced log-likelihood of ``y``; ones if it cannot be learnt."""
    k = len(logs)
    if k == 0 or len(y) == 0 or len(np.unique(y)) < 2:
        return np.ones(k)
    stack = np.stack([np.maximum(lp, np.log(1e-6)) for lp in logs])  # (k, N, 3)
    counts = np.bincount(y, minlength=N_LABELS).astype(np.float64)
    w = 1.0 / np.maximum(counts[y], 1.0)
    w /= w.sum()
    rows = np.arange(len(y))

    def nll(a: np.ndarray) -> tuple[float, np.ndarray]:
        z = np.einsum("k,knl->nl", a, stack) + log_prior
        logp = z - logsumexp(z, axis=1, keepdims=True)
        p = np.exp(logp)
        onehot = np.zeros_like(p)
        onehot[rows, y] = 1.0
        # d(-log p_y)/dz = p - onehot, dz/da_k = stack[k]
        grad = np.einsum("n,nl,knl->k", w, p - onehot, stack) + 2 * ridge * (a - 1.0)
        return float(-(w * logp[rows, y]).sum() + ridge * ((a - 1.0) ** 2).sum()), grad

    res = minimize(nll, np.ones(k), jac=True, method="L-BFGS-B", bounds=[bounds] * k)
    return np.asarray(res.x if res.success or np.isfinite(res.fun) else np.ones(k))
