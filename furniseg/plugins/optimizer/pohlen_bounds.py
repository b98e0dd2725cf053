"""Bounds on the number of elements and the pruning step of the 2016 baseline [26].

Pohlen, Badami, Mathias, Leibe (WACV 2016) bound the dimension of the selection from the
rectangle shapes alone, decoupled from appearance (2017 paper §3.2.1), then prune the pool
before annealing at each fixed dimension. Definitions used here (``thr`` = 0.15, the
overlap limit of Eq. 7's hard barrier; "compatible" = every pair overlaps at most ``thr``
of the smaller area):

* **confident hypotheses** C: the rectangles r whose best entry weight
  max_l w(r, l) >= ``confidence``, with w the weight the energy reads (Eq. 8: the
  weighting's p(l | r, I) times the objectness stage's P(r is one whole element),
  ``core.energy.entry_weights``) -- the detections a detector would keep, scored as
  objectness x class probability. Never empty (the best-weighted rectangle at least). With
  no objectness stage w = p(l | r, I), whose maximum over the three labels is >= 1/3, so any
  ``confidence`` <= 1/3 keeps every rectangle: the shape-only bounds of [26].
  Why: the packing number over a pool that holds every fragment of every element (splits,
  same-size twins, ~1,000 rectangles) counts fragments, not elements (K_max 38.6 against
  6.7 true elements on the synthetic benchmark); over C it counts the elements the pool
  believes in (docs/baseline.md has the figures).
* **packing number** K_max: the largest number of pairwise compatible rectangles of C,
  i.e. a maximum independent set of C's conflict graph -- found by min-degree greedy
  plus iterated local search ((1,2)-swaps, forced insertions). Among packings of that size
  the one covering more area is kept. A heuristic: the true maximum may be larger.
* **cover number** K_min: the smallest K for which some compatible selection of K
  rectangles covers at least ``cover_fraction`` of the front Ω (coverage counted to second
  order, Σ|r| - Σ|r_i ∩ r_j|, exact when no three overlap). Each K's best cover is grown
  from the K-1 one and improved by 1-for-1 swaps. If no K <= K_max reaches it, "well"
  falls back to ``cover_fraction`` of the best coverage found.
* **pruning**: for each packing rectangle p, keep the hypotheses *of the whole pool* (not
  only C) with IoU >= ``iou`` to p, or >= ``iou_modular`` if p is *modular*: another
  packing rectangle has width and height each within ``modular_tol`` px of p's. The cover
  number and the chains work on this pruned pool.
"""

from __future__ import annotations

import numpy as np

from furniseg.core.geometry import box_iou


def confident_set(weights: np.ndarray, threshold: float) -> np.ndarray:
    """Sorted indices of the confident hypotheses: rows of the (N, 3) entry weights whose
    maximum is >= ``threshold``; the best row when none is (so the bounds always exist)."""
    w = np.asarray(weights, dtype=np.float64)
    if len(w) == 0:
        return np.zeros(0, dtype=np.int64)
    w = w.reshape(len(w), -1)
    best = w.max(axis=1)
    keep = best >= threshold
    if not keep.any():
        keep[int(np.argmax(best))] = True
    return np.flatnonzero(keep).astype(np.int64)


def conflict_graph(ratio: np.ndarray, threshold: float) -> np.ndarray:
    """(N, N) bool: pairs overlapping more than ``threshold`` of the smaller area."""
    adj = np.asarray(ratio) > threshold
    np.fill_diagonal(adj, False)
    return adj


def _maximalise(adj: np.ndarray, chosen: np.ndarray, areas: np.ndarray) -> bool:
    """Add free vertices (no chosen neighbour), fewest free neighbours first."""
    grew = False
    while True:
        free = ~chosen & ~adj[:, chosen].any(axis=1)
        if not free.any():
            return grew
        idx = np.flatnonzero(free)
        deg = adj[np.ix_(idx, idx)].sum(axis=1)
        order = np.lexsort((areas[idx], deg))  # fewest free neighbours, then smallest
        chosen[idx[order[0]]] = True
        grew = True


def _local_search(adj: np.ndarray, chosen: np.ndarray, areas: np.ndarray) -> None:
    """(1,2)-swaps raise the count; (1,1)-swaps to a larger rectangle raise the area."""
    eye = np.eye(len(areas), dtype=bool)
    for _ in range(10 * len(areas) + 10):
        _maximalise(adj, chosen, areas)
        tight = adj[:, chosen].sum(axis=1)
        moved = False
        for x in np.flatnonzero(chosen):
            cand = np.flatnonzero(~chosen & (tight == 1) & adj[x])
            if len(cand) >= 2:
                ok = ~adj[np.ix_(cand, cand)] & ~eye[np.ix_(cand, cand)]
                ii, jj = np.nonzero(ok)
                if len(ii):
                    chosen[x] = False
                    chosen[cand[ii[0]]] = chosen[cand[jj[0]]] = True
                    moved = True
                    break
            bigger = cand[areas[cand] > areas[x] + 1e-9]
            if len(bigger):
                chosen[x] = False
                chosen[bigger[np.argmax(areas[bigger])]] = True
                moved = True
                break
        if not moved:
            return


def packing_number(
    ratio: np.ndarray,
    areas: np.ndarray,
    threshold: float = 0.15,
    iterations: int = 100,
    seed: int = 0,
) -> tuple[int, np.ndarray]:
    """K_max and the packing (sorted indices): the most rectangles with no pair
    overlapping more than ``threshold`` of the smaller area."""
    n = len(areas)
    if n == 0:
        return 0, np.zeros(0, dtype=np.int64)
    areas = np.asarray(areas, dtype=np.float64)
    adj = conflict_graph(ratio, threshold)
    chosen = np.zeros(n, dtype=bool)
    _local_search(adj, chosen, areas)
    best = chosen.copy()
    rng = np.random.default_rng(seed)
    for _ in range(iterations if n > 1 else 0):
        trial = best.copy()
        outside = np.flatnonzero(~trial)
        if len(outside) == 0:
            break
        v = int(rng.choice(outside))  # forced insertion: a perturbation of iterated LS
        trial[adj[v]] = False
        trial[v] = True
        _local_search(adj, trial, areas)
        if (trial.sum(), areas[trial].sum()) > (best.sum(), areas[best].sum()):
            best = trial
    idx = np.flatnonzero(best).astype(np.int64)
    return len(idx), idx


def coverage(inter: np.ndarray, areas: np.ndarray, omega: float, sel: np.ndarray) -> float:
    """Share of the front covered by ``sel`` (second-order inclusion-exclusion)."""
    sel = np.asarray(sel, dtype=np.int64)
    if len(sel) == 0:
        return 0.0
    sub = inter[np.ix_(sel, sel)]
    return float((areas[sel].sum() - np.triu(sub, 1).sum()) / omega)


def _improve_cover(
    adj: np.ndarray, inter: np.ndarray, areas: np.ndarray, omega: float, sel: list[int]
) -> list[int]:
    """1-for-1 swaps to a compatible rectangle while the coverage grows."""
    n = len(areas)
    cur = coverage(inter, areas, omega, np.array(sel))
    for _ in range(50):
        moved = False
        for i in range(len(sel)):
            others = np.array(sel[:i] + sel[i + 1 :], dtype=np.int64)
            ok = np.ones(n, dtype=bool)
            ok[sel] = False
            if len(others):
                ok &= ~adj[:, others].any(axis=1)
            if not ok.any():
                continue
            base = coverage(inter, areas, omega, others)
            gain = (areas - inter[:, others].sum(axis=1)) / omega
            gain[~ok] = -np.inf
            v = int(np.argmax(gain))
            if base + gain[v] > cur + 1e-9:
                sel[i] = v
                cur = base + float(gain[v])
                moved = True
        if not moved:
            break
    return sel


def cover_number(
    ratio: np.ndarray,
    inter: np.ndarray,
    areas: np.ndarray,
    omega: float,
    k_max: int,
    cover_fraction: float = 0.9,
    threshold: float = 0.15,
) -> tuple[int, dict[int, np.ndarray], dict[int, float]]:
    """K_min, and for each K tried its best compatible cover and that cover's coverage."""
    n = len(areas)
    if n == 0 or k_max < 1:
        return 0, {}, {}
    areas = np.asarray(areas, dtype=np.float64)
    adj = conflict_graph(ratio, threshold)
    covers: dict[int, np.ndarray] = {}
    share: dict[int, float] = {}
    sel: list[int] = []
    for k in range(1, k_max + 1):
        ok = np.ones(n, dtype=bool)
        ok[sel] = False
        if sel:
            ok &= ~adj[:, sel].any(axis=1)
        if not ok.any():
            break
        gain = areas - (inter[:, sel].sum(axis=1) if sel else 0.0)
        gain[~ok] = -np.inf
        sel = _improve_cover(adj, inter, areas, omega, [*sel, int(np.argmax(gain))])
        covers[k] = np.sort(np.array(sel, dtype=np.int64))
        share[k] = coverage(inter, areas, omega, covers[k])
        if share[k] >= cover_fraction:
            return k, covers, share
    target = cover_fraction * max(share.values())
    return min(k for k, c in share.items() if c >= target), covers, share


def modular_flags(boxes: np.ndarray, tol: float = 30.0) -> np.ndarray:
    """For each box: does another box have width and height each within ``tol`` px?"""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    w = boxes[:, 2] - boxes[:, 0]
    h = boxes[:, 3] - boxes[:, 1]
    near = (np.abs(w[:, None] - w[None, :]) <= tol) & (np.abs(h[:, None] - h[None, :]) <= tol)
    np.fill_diagonal(near, False)
    return near.any(axis=1)


def prune(
    boxes: np.ndarray,
    packing: np.ndarray,
    iou: float = 0.45,
    iou_modular: float = 0.8,
    modular_tol: float = 30.0,
) -> np.ndarray:
    """Sorted indices of the hypotheses kept: IoU >= ``iou`` with some packing rectangle,
    >= ``iou_modular`` with a modular one. The packing rectangles themselves are kept."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    packing = np.asarray(packing, dtype=np.int64)
    if len(packing) == 0:
        return np.zeros(0, dtype=np.int64)
    pboxes = boxes[packing]
    need = np.where(modular_flags(pboxes, modular_tol), iou_modular, iou)
    keep = (box_iou(boxes, pboxes) >= need[None, :] - 1e-12).any(axis=1)
    keep[packing] = True
    return np.flatnonzero(keep).astype(np.int64)
