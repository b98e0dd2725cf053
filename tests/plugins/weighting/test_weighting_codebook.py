from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from furniseg.plugins.weighting.codebook import learn_codebook, project_simplex, simplex_fit


def _reference(x: np.ndarray, c: np.ndarray, sum_to_one: bool) -> tuple[np.ndarray, float]:
    """SLSQP on the same QP, from several starts (the reference the issue asks for)."""
    j = c.shape[0]
    cons = [{"type": "eq" if sum_to_one else "ineq", "fun": lambda p: 1.0 - p.sum()}]
    best = None
    for start in [np.full(j, 1.0 / j), *np.eye(j)]:
        res = minimize(
            lambda p: float(np.sum((x - p @ c) ** 2)),
            start,
            jac=lambda p: -2.0 * c @ (x - p @ c),
            bounds=[(0.0, 1.0)] * j,
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        if best is None or res.fun < best.fun:
            best = res
    return best.x, float(best.fun)


@pytest.mark.parametrize("sum_to_one", [True, False])
@pytest.mark.parametrize("j", [1, 2, 4, 6, 10])
def test_simplex_fit_matches_scipy(j, sum_to_one):
    rng = np.random.default_rng(j + 10 * sum_to_one)
    d = 30
    c = rng.random((j, d))
    # patches: some inside the hull, some far outside, some scaled down (Σπ < 1 optimal)
    x = np.concatenate(
        [
            rng.dirichlet(np.ones(j), 5) @ c + 0.05 * rng.normal(size=(5, d)),
            rng.random((5, d)) * 2.0,
            0.3 * (rng.dirichlet(np.ones(j), 5) @ c),
        ]
    )
    pi, resid = simplex_fit(x, c, sum_to_one)
    assert (pi >= 0).all()
    if sum_to_one:
        np.testing.assert_allclose(pi.sum(1), 1.0, atol=1e-9)
    else:
        assert (pi.sum(1) <= 1 + 1e-9).all()
    np.testing.assert_allclose(resid, ((x - pi @ c) ** 2).sum(1), rtol=1e-8, atol=1e-9)
    for i in range(len(x)):
        ref_pi, ref_obj = _reference(x[i], c, sum_to_one)
        assert resid[i] <= ref_obj + 1e-6 * max(1.0, ref_obj)
        assert resid[i] >= ref_obj - 1e-5 * max(1.0, ref_obj)  # not better than optimal
        if j <= 4:  # strictly convex for generic C: the minimiser is unique
            np.testing.assert_allclose(pi[i], ref_pi, atol=1e-4)


def test_simplex_fit_empty_and_projection():
    c = np.random.default_rng(0).random((3, 5))
    pi, resid = simplex_fit(np.zeros((0, 5)), c)
    assert pi.shape == (0, 3) and resid.shape == (0,)
    p = project_simplex(np.array([[0.2, 0.2, 0.2], [5.0, -1.0, 0.0], [-1.0, -2.0, -3.0]]))
    np.testing.assert_allclose(p.sum(1), 1.0)
    np.testing.assert_allclose(p[1], [1.0, 0.0, 0.0])


def test_codebook_prefers_its_own_class():
    rng = np.random.default_rng(3)
    m = 12

    def patches(kind: str, n: int) -> np.ndarray:
        out = np.zeros((n, m, m))
        for k in range(n):
            if kind == "centre":  # handle in the middle
                r = rng.integers(4, 8)
                out[k, r, 3:9] = 1.0
            else:  # handle near a side edge
                col = rng.choice([1, 10])
                out[k, 3:9, col] = 1.0
        return (out + 0.05 * rng.random(out.shape)).reshape(n, -1)

    a_train, b_train = patches("centre", 40), patches("edge", 40)
    ca, err_a = learn_codebook(a_train, 4, seed=0)
    cb, _ = learn_codebook(b_train, 4, seed=0)
    assert (ca >= 0).all() and np.isfinite(err_a)
    a_test, b_test = patches("centre", 20), patches("edge", 20)
    _, ra_a = simplex_fit(a_test, ca)
    _, ra_b = simplex_fit(b_test, ca)
    _, rb_a = simplex_fit(a_test, cb)
    _, rb_b = simplex_fit(b_test, cb)
    assert (ra_a < rb_a).all()  # class-A patches are explained better by A's codebook
    assert (rb_b < ra_b).all()
    # learning lowers the error against the initial random codewords
    init = a_train[:4]
    assert err_a < simplex_fit(a_train, init)[1].mean()
