"""Appearance codebooks (paper Eq. 2, after Pohlen et al. 2016).

A class's codebook is a non-negative matrix ``C`` (J, D) of codewords over flattened
M×M gradient patches. A patch ``x`` is explained by the best convex combination of the
codewords, the constrained fit

    min_π ‖x − πC‖²   s.t.  π ≥ 0,  Σπ = 1   (paper)   or   Σπ ≤ 1   (release),

solved here for all patches at once by exact enumeration of the faces of the feasible
set: for J ≤ 8 codewords there are at most 2·255 + 1 faces, on each the equality-
constrained least-squares solution is an affine function of ``b = Cx`` with a matrix that
does not depend on ``x`` (precomputed once), and the optimum is the best feasible face
solution (the problem is convex, so the optimum is the minimiser over its own face).
Larger J falls back to batched accelerated projected gradient.
"""

from __future__ import annotations

import itertools

import numpy as np

_RIDGE = 1e-10
_MAX_ENUM_J = 8


def project_simplex(v: np.ndarray, sum_to_one: bool = True) -> np.ndarray:
    """Euclidean projection of each row onto {π ≥ 0, Σπ = 1} (or Σπ ≤ 1)."""
    if not sum_to_one:
        clipped = np.maximum(v, 0.0)
        inside = clipped.sum(axis=1) <= 1.0
        if inside.all():
            return clipped
        out = clipped
        out[~inside] = project_simplex(v[~inside], True)
        return out
    n, j = v.shape
    u = -np.sort(-v, axis=1)
    css = np.cumsum(u, axis=1) - 1.0
    idx = np.arange(1, j + 1)
    cond = u - css / idx > 0
    rho = j - 1 - np.argmax(cond[:, ::-1], axis=1)
    theta = css[np.arange(n), rho] / (rho + 1)
    return np.maximum(v - theta[:, None], 0.0)


def _faces(j: int, sum_to_one: bool) -> list[tuple[tuple[int, ...], bool]]:
    """(support, sum-constraint active) for every face of the feasible set."""
    faces = []
    for k in range(1, j + 1):
        for s in itertools.combinations(range(j), k):
            faces.append((s, True))
            if not sum_to_one:
                faces.append((s, False))
    return faces


def _face_maps(gram: np.ndarray, sum_to_one: bool):
    """For each face, (support, A, c) with π_S = b_S @ A.T + c (KKT solution)."""
    j = gram.shape[0]
    maps = []
    for s, active in _faces(j, sum_to_one):
        g = gram[np.ix_(s, s)] + _RIDGE * np.eye(len(s))
        if active:
            kkt = np.zeros((len(s) + 1, len(s) + 1))
            kkt[:-1, :-1], kkt[:-1, -1], kkt[-1, :-1] = g, 1.0, 1.0
            inv = np.linalg.pinv(kkt)
            maps.append((s, inv[:-1, :-1], inv[:-1, -1]))
        else:
            maps.append((s, np.linalg.pinv(g), np.zeros(len(s))))
    return maps


def simplex_fit(
    x: np.ndarray, codebook: np.ndarray, sum_to_one: bool = True, pg_iters: int = 300
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 2's constrained fit of every row of ``x`` (N, D) by ``codebook`` (J, D).

    Returns (π (N, J), squared residual ‖x − πC‖² (N,)), vectorised over N."""
    x = np.asarray(x)
    if x.dtype not in (np.float32, np.float64):
        x = x.astype(np.float64)
    c = np.asarray(codebook, dtype=np.float64)
    n, j = x.shape[0], c.shape[0]
    gram = c @ c.T
    # the big products stay in the patches' precision; the J-dim QP runs in float64
    b = (x @ c.T.astype(x.dtype)).astype(np.float64)  # (N, J)
    xx = np.einsum("nd,nd->n", x, x).astype(np.float64)
    if n == 0:
        return np.zeros((0, j)), np.zeros((0,))
    if j > _MAX_ENUM_J:
        pi = _projected_gradient(b, gram, sum_to_one, pg_iters)
    else:
        best = np.full(n, np.inf)
        pi = np.zeros((n, j))
        if not sum_to_one:  # the empty face: π = 0
            best = np.zeros(n)
        for s, a, off in _face_maps(gram, sum_to_one):
            bs = b[:, s]
            p = bs @ a.T + off
            feasible = (p >= -1e-12).all(axis=1)
            if not sum_to_one:
                feasible &= p.sum(axis=1) <= 1.0 + 1e-12
            gs = gram[np.ix_(s, s)]
            # objective minus ‖x‖²: −2 πᵀb + πᵀGπ
            obj = (((p @ gs) - 2.0 * bs) * p).sum(axis=1)
            better = feasible & (obj < best - 1e-15)
            if better.any():
                best = np.where(better, obj, best)
                full = np.zeros((int(better.sum()), j))
                full[:, s] = np.maximum(p[better], 0.0)
                pi[better] = full
    resid = xx + (((pi @ gram) - 2.0 * b) * pi).sum(axis=1)
    return pi, np.maximum(resid, 0.0)


def _projected_gradient(b: np.ndarray, gram: np.ndarray, sum_to_one: bool, iters: int):
    """FISTA on ½πᵀGπ − πᵀb over the simplex, all rows at once."""
    n, j = b.shape
    step = 1.0 / max(np.linalg.eigvalsh(gram).max(), 1e-12)
    pi = np.full((n, j), 1.0 / j)
    y, t = pi.copy(), 1.0
    for _ in range(iters):
        new = project_simplex(y - step * (y @ gram - b), sum_to_one)
        t_new = 0.5 * (1 + np.sqrt(1 + 4 * t * t))
        y = new + ((t - 1) / t_new) * (new - pi)
        pi, t = new, t_new
    return pi


def learn_codebook(
    x: np.ndarray,
    n_words: int,
    sum_to_one: bool = True,
    restarts: int = 3,
    iters: int = 100,
    seed: int = 0,
    tol: float = 1e-6,
) -> tuple[np.ndarray, float]:
    """Learn a non-negative codebook (J, D) for patches ``x`` (n, D) by alternating the
    constrained coefficient fit and a non-negative codeword update (NMF-like), keeping the
    best of ``restarts`` random initialisations. Returns (codebook, mean squared error)."""
    x = np.asarray(x, dtype=np.float64)
    n, d = x.shape
    rng = np.random.default_rng(seed)
    best_c, best_err = np.zeros((n_words, d)), np.inf
    if n == 0:
        return best_c, float("inf")
    for _ in range(restarts):
        c = x[rng.choice(n, size=n_words, replace=n < n_words)].copy()
        c += 1e-3 * rng.random(c.shape) * (x.mean() + 1e-9)
        prev = np.inf
        for _ in range(iters):
            pi, resid = simplex_fit(x, c, sum_to_one)
            err = float(resid.mean())
            c = _update_codewords(x, pi, c)
            if prev - err <= tol * max(prev, 1e-12):
                break
            prev = err
        _, resid = simplex_fit(x, c, sum_to_one)
        err = float(resid.mean())
        if err < best_err:
            best_c, best_err = c, err
    return best_c, best_err


def _update_codewords(x: np.ndarray, pi: np.ndarray, c: np.ndarray, steps: int = 10):
    """A few projected-gradient steps on min_{C ≥ 0} ‖X − ΠC‖² (warm start from C); a
    codeword no patch uses is re-seeded on the worst-explained patch."""
    pp = pi.T @ pi
    px = pi.T @ x
    lip = max(np.linalg.eigvalsh(pp).max(), 1e-12)
    for _ in range(steps):
        c = np.maximum(c - (pp @ c - px) / lip, 0.0)
    unused = pi.sum(axis=0) < 1e-9
    if unused.any():
        worst = np.argsort(-((x - pi @ c) ** 2).sum(axis=1))[: int(unused.sum())]
        c[unused] = x[worst]
    return c
