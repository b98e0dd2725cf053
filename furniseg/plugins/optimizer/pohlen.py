"""The 2016 baseline [26] (Pohlen, Badami, Mathias, Leibe, WACV 2016) as an optimizer plugin.

What the 2017 paper compares itself with (its Tables 1-3, row "[26]"): bounds on the
number of elements from the rectangle shapes (here: the shapes of the confident hypotheses,
see ``pohlen_bounds``), a pruning of the pool, one simulated annealing chain at each fixed
dimension K between the bounds, and the most modular of the chains' answers. Bounds and
pruning: ``pohlen_bounds``; the fixed-K chain: ``pohlen_chain``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from furniseg.core import sampler
from furniseg.core.energy import EnergyContext, State, total_energy
from furniseg.core.interfaces import Optimizer
from furniseg.core.modularity import layout_spread, leaf_clusters
from furniseg.core.registry import OPTIMIZER
from furniseg.core.types import N_LABELS, Selection, WeightedPool
from furniseg.plugins.optimizer.pohlen_bounds import (
    confident_set,
    cover_number,
    packing_number,
    prune,
)
from furniseg.plugins.optimizer.pohlen_chain import run_chain

NO_DEPTH_FACTOR = "no_depth"  # a weighting may put its depth-free p(l | r, I) here


def fixed_labels(pool: WeightedPool) -> np.ndarray:
    """Labels as in [26]: the argmax of the weighting, without depth cues when the weighting
    provides a depth-free variant (``pool.factors["no_depth"]``, (N, 3)); otherwise the
    argmax of ``pool.probs`` (depth-free whenever depth is off)."""
    probs = pool.factors.get(NO_DEPTH_FACTOR, pool.probs)
    probs = np.asarray(probs, dtype=np.float64)
    if probs.shape != (len(pool), N_LABELS):
        probs = np.asarray(pool.probs, dtype=np.float64)
    return probs.reshape(-1, N_LABELS).argmax(axis=1).astype(np.int64)


def sub_context(ctx: EnergyContext, keep: np.ndarray) -> EnergyContext:
    """The energy context of the rectangles ``keep`` only (same front, same Ω)."""
    ix = np.ix_(keep, keep)
    return EnergyContext(
        boxes=ctx.boxes[keep], probs=ctx.probs[keep], front_size=ctx.front_size,
        areas=ctx.areas[keep], widths=ctx.widths[keep], heights=ctx.heights[keep],
        inter=ctx.inter[ix], ratio=ctx.ratio[ix], omega=ctx.omega,
        max_elements=ctx.max_elements,
    )  # fmt: skip


@dataclass
class ChainAnswer:
    """The best state of the chain at one K, scored for the final choice."""

    k: int
    entries: list[int]  # entries of the pruned context
    energy: float
    feasible: bool  # no pair overlapping more than the overlap threshold
    modular_share: float
    layout_spread: float


def score_state(
    ctx: EnergyContext, entries: list[int], terms: Sequence[Any], tol: float, thr: float
) -> ChainAnswer:
    rects = np.asarray(entries, dtype=np.int64) // N_LABELS
    w, h = ctx.widths[rects], ctx.heights[rects]
    clusters = leaf_clusters(w, h, tol)
    share = sum(len(c) for c in clusters if len(c) >= 2) / max(len(rects), 1)
    spread = layout_spread(clusters, w / ctx.front_size[1], h / ctx.front_size[0])
    worst = ctx.ratio[np.ix_(rects, rects)].max() if len(rects) > 1 else 0.0
    energy = total_energy(ctx, State(ctx, entries), list(terms))
    return ChainAnswer(len(rects), list(entries), energy, bool(worst <= thr), share, spread)


def most_modular(answers: Sequence[ChainAnswer]) -> int:
    """Index of the most modular answer. Lexicographic, smaller is better:

    1. infeasible last (some pair overlaps more than the overlap threshold);
    2. the highest *modular share*: the share of elements that have a sibling in the
       modularity tree (``furniseg.core.modularity``: another element whose width and
       height each differ by <= ``tree_tol`` px);
    3. the lowest layout variance over that tree (Eq. 10, in front widths/heights);
    4. the lowest energy (the terms passed in), then the smaller K.
    """
    keys = [(not a.feasible, -a.modular_share, a.layout_spread, a.energy, a.k) for a in answers]
    return int(min(range(len(answers)), key=keys.__getitem__))


@OPTIMIZER.register("pohlen")
class Pohlen(sampler.Annealing, Optimizer):
    """Fixed-dimension simulated annealing between shape bounds, most modular answer.

    1. Packing number K_max over the *confident* hypotheses (best entry weight
       max_l w(r, l) >= ``confidence``, w = Eq. 8's weight: p(l | r, I) times the objectness),
       the pruning step around that packing over the whole pool, cover number K_min on the
       pruned pool (definitions in ``pohlen_bounds``; thresholds ``overlap_threshold``,
       ``cover_fraction``, ``iou``, ``iou_modular``, ``modular_tol``; K_max is capped at
       ``k_max``). ``confidence: 0`` is the shape-only packing over the whole pool.
    2. For every K in [K_min, K_max]: one annealing chain over the pruned pool, exchange
       moves only, the energy ``terms`` passed in (the ones ``rjmcmc`` gets), geometric
       cooling T0 -> T_min by ``alpha`` with ``steps_per_temp`` proposals per temperature
       and the frozen stop ``patience`` (defaults = ``optimizer=rjmcmc``'s, so one chain
       costs one rjMCMC run). It starts from the K largest packing rectangles.
    3. The answer is :func:`most_modular` among the chains' best states.

    Labels are not inferred jointly: each rectangle keeps :func:`fixed_labels` (argmax of
    the weighting), as in [26]. ``fixed_k``: run the single chain at that K instead (on the
    pruned pool, or the whole pool if the pruned one is smaller; clipped to the pool size).
    ``backend``: ``fast`` (compiled), ``reference`` (Python), ``auto``.
    """

    def __init__(
        self,
        T0: float = 1.0,
        T_min: float = 0.001,
        alpha: float = 0.97,
        steps_per_temp: int = 1000,
        patience: int = 0,
        overlap_threshold: float = 0.15,
        confidence: float = 0.3,
        cover_fraction: float = 0.9,
        iou: float = 0.45,
        iou_modular: float = 0.8,
        modular_tol: float = 30.0,
        tree_tol: float = 10.0,
        packing_iterations: int = 100,
        k_max: int = 64,
        fixed_k: int | None = None,
        backend: Literal["auto", "fast", "reference"] = "auto",
    ) -> None:
        self.T0 = T0
        self.T_min = T_min
        self.alpha = alpha
        self.steps_per_temp = steps_per_temp
        self.patience = patience
        self.overlap_threshold = overlap_threshold
        self.confidence = confidence
        self.cover_fraction = cover_fraction
        self.iou = iou
        self.iou_modular = iou_modular
        self.modular_tol = modular_tol
        self.tree_tol = tree_tol
        self.packing_iterations = packing_iterations
        self.k_max = k_max
        self.fixed_k = fixed_k
        self.backend = backend

    def bounds(
        self, ctx: EnergyContext, seed: int = 0
    ) -> tuple[int, int, np.ndarray, np.ndarray, dict[int, float], int]:
        """(K_min, K_max, packing, kept rectangles, coverage by K, size of the confident
        set); K_max is capped. Indices are into the whole pool."""
        thr = self.overlap_threshold
        conf = confident_set(ctx.probs, self.confidence)
        ix = np.ix_(conf, conf)
        _, packing = packing_number(ctx.ratio[ix], ctx.areas[conf], thr,
                                    self.packing_iterations, seed)  # fmt: skip
        packing = conf[packing]
        keep = prune(ctx.boxes, packing, self.iou, self.iou_modular, self.modular_tol)
        sub = sub_context(ctx, keep)
        k_hi = int(min(len(packing), self.k_max, ctx.max_elements))
        k_lo, _, share = cover_number(
            sub.ratio, sub.inter, sub.areas, sub.omega, k_hi, self.cover_fraction, thr
        )
        return int(k_lo), k_hi, packing, keep, share, len(conf)

    def select(
        self, pool: WeightedPool, terms: Sequence[Any], moves: Sequence[Any], seed: int
    ) -> Selection:
        """``moves`` is ignored: the baseline's chains use exchange moves only."""
        t_start = time.perf_counter()
        terms = list(terms)
        temps = self.schedule().temperatures()
        if len(pool) == 0:
            return Selection(np.zeros(0, dtype=np.int64), 0.0, info=_empty_info())
        ctx = EnergyContext.from_pool(pool, max_elements=64)
        labels = fixed_labels(pool)
        k_lo, k_hi, packing, keep, cover_share, n_conf = self.bounds(ctx, seed)
        bounds_s = time.perf_counter() - t_start
        n_packing = len(packing)
        if self.fixed_k is not None:
            k = int(min(max(int(self.fixed_k), 1), len(pool), ctx.max_elements))
            if k > len(keep):
                keep = np.arange(len(pool), dtype=np.int64)
            ks = [k]
        else:
            ks = list(range(k_lo, k_hi + 1))
        sub = sub_context(ctx, keep)
        sub_labels = labels[keep]
        # start: the K largest packing rectangles, then (fixed_k only) the largest others
        pos = np.searchsorted(keep, packing)
        rest = np.setdiff1d(np.arange(len(keep)), pos)
        order = np.concatenate([pos[np.argsort(-sub.areas[pos], kind="stable")],
                                rest[np.argsort(-sub.areas[rest], kind="stable")]])  # fmt: skip
        answers, results = [], []
        for k in ks:
            res = run_chain(sub, terms, sub_labels, temps, int(self.steps_per_temp),
                            _chain_seed(seed, k), order[:k].tolist(), self.backend,
                            int(self.patience))  # fmt: skip
            results.append(res)
            answers.append(
                score_state(sub, res.best_entries, terms, self.tree_tol, self.overlap_threshold)
            )
        pick = most_modular(answers)
        best = answers[pick]

        def to_pool(sub_entries: list[int]) -> np.ndarray:
            rects = keep[np.asarray(sub_entries, dtype=np.int64) // N_LABELS]
            return rects * N_LABELS + labels[rects]

        entries = to_pool(best.entries)
        n_prop = sum(r.proposals for r in results)
        n_acc = sum(sum(r.accepted.values()) for r in results)
        chain_s = sum(r.seconds for r in results)
        info = {
            "trace": np.concatenate([r.trace for r in results]),
            "acceptance": n_acc / n_prop if n_prop else 0.0,
            "acceptance_by_move": {"exchange": n_acc / n_prop if n_prop else 0.0},
            "proposals": n_prop,
            "proposals_per_s": n_prop / chain_s if chain_s > 0 else 0.0,
            "seconds": time.perf_counter() - t_start,
            "chain_seconds": chain_s,
            "bounds_seconds": bounds_s,
            "backend": results[0].backend,
            "k_bounds": (k_lo, k_hi),
            "packing_number": n_packing,
            "cover_number": k_lo,
            "cover_share_by_k": {int(k): float(v) for k, v in cover_share.items()},
            "ks": ks,
            "chosen_k": best.k,
            "energy_by_k": {a.k: a.energy for a in answers},
            "modular_share_by_k": {a.k: a.modular_share for a in answers},
            "layout_spread_by_k": {a.k: a.layout_spread for a in answers},
            "feasible_by_k": {a.k: a.feasible for a in answers},
            "entries_by_k": {a.k: to_pool(a.entries) for a in answers},
            "trace_by_k": {k: r.trace for k, r in zip(ks, results, strict=True)},
            "pool_size": len(pool),
            "confident_size": n_conf,
            "pruned_size": len(keep),
            "temperatures": temps,
        }
        return Selection(entries=entries.astype(np.int64), energy=best.energy, info=info)


def _chain_seed(seed: int, k: int) -> int:
    """Independent, reproducible streams per K (SplitMix64 decorrelates nearby seeds)."""
    return (int(seed) * 1_000_003 + 7919 * int(k)) & ((1 << 63) - 1)


def _empty_info() -> dict[str, Any]:
    return {
        "trace": np.zeros(0), "acceptance": 0.0, "acceptance_by_move": {}, "proposals": 0,
        "proposals_per_s": 0.0, "seconds": 0.0, "k_bounds": (0, 0), "energy_by_k": {},
    }  # fmt: skip
