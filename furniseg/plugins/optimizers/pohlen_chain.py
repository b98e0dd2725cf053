"""Simulated annealing at a fixed number of elements K, the chain of the baseline [26].

The only move is an exchange of one element for a rectangle not in the state (symmetric,
so the acceptance is min(1, (π(S*)/π(S))^(1/T)), paper Eq. 19). Labels are not sampled:
each rectangle carries a fixed label (the argmax of the weighting, as in [26]), so an
entry is ``r * 3 + label[r]``. The energy is the caller's list of terms.

Two paths run the same chain, draw for draw (one uniform for the mixture pick, as
``furniseg.core.sampler.step`` does, then the slot, the rectangle, the acceptance
uniform): :func:`run_reference` over the term objects with
``furniseg.core.sampler.run_reference`` and a :class:`FixedLabelExchange` kernel, and
:func:`run_fast`, one compiled loop built from the compiled sampler's per-term pieces.
The compiled path is used only when the sampler exposes those pieces and every term has a
compiled twin; otherwise the reference path runs (``info["backend"]`` says which).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numba import njit

from furniseg.core import sampler
from furniseg.core.energy import (
    EnergyContext,
    EnergyTerm,
    Move,
    MoveKernel,
    SplitMix64,
    State,
    draw_free_rect,
)
from furniseg.core.errors import ConfigError
from furniseg.core.types import N_LABELS

try:  # the compiled sampler's building blocks (same maths as the terms' next_cache/value)
    from furniseg.core.modularity import clusters
    from furniseg.core.sampler import (
        _candidate_links,
        _pair_change,
        _rand,
        _randint,
        _row,
        _term_value,
        _tree_value,
    )

    HAVE_FAST = True
except ImportError:  # pragma: no cover - the sampler changed; the reference path still runs
    HAVE_FAST = False


class FixedLabelExchange(MoveKernel):
    """Exchange one element (uniform slot) for a free rectangle (uniform) with its fixed
    label. Not registered: it exists for the baseline's fixed-dimension chain only."""

    reverse = "exchange"
    key = "exchange"
    plugin_name = "exchange"

    def __init__(self, labels: np.ndarray) -> None:
        self.labels = np.asarray(labels, dtype=np.int64)

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        k = state.k
        slot = rng.integers(k)
        if k >= ctx.n_rects:
            return None
        r = draw_free(rng, ctx, state)
        return Move("exchange", slot=slot, add=r * N_LABELS + int(self.labels[r]))


def draw_free(rng: SplitMix64, ctx: EnergyContext, state: State) -> int:
    """A rectangle not in the state, uniformly: rejection while at most half the pool is
    taken (<= 2 draws expected), else the m-th free one -- at K near the packing number
    the pruned pool is often barely larger than K and rejection would spin."""
    n, k = ctx.n_rects, state.k
    if 2 * k <= n:
        return draw_free_rect(rng, ctx, state)
    m = rng.integers(n - k)
    return int(np.flatnonzero(state.slot_of_rect < 0)[m])


def fast_ok(terms: Sequence[EnergyTerm]) -> bool:
    return HAVE_FAST and all("fast_spec" in type(t).__dict__ for t in terms)


def run_reference(
    ctx: EnergyContext,
    terms: Sequence[EnergyTerm],
    labels: np.ndarray,
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: Sequence[int],
) -> sampler.ChainResult:
    """The readable chain: the sampler's own loop with the exchange-only kernel."""
    entries = [int(r) * N_LABELS + int(labels[r]) for r in start]
    res = sampler.run_reference(
        ctx, list(terms), [FixedLabelExchange(labels)], temperatures, steps_per_temp, seed, entries
    )
    res.backend = "reference"
    return res


def run_fast(
    ctx: EnergyContext,
    terms: Sequence[EnergyTerm],
    labels: np.ndarray,
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: Sequence[int],
) -> sampler.ChainResult:
    """The same chain as :func:`run_reference`, compiled."""
    codes, weights, params, sims = sampler.pack_terms(ctx, terms)
    k = len(start)
    trace = np.zeros(len(temperatures))
    best = np.zeros(k, dtype=np.int64)
    final = np.zeros(k, dtype=np.int64)
    counts = np.zeros(2, dtype=np.int64)
    t0 = time.perf_counter()
    best_e = _fixed_k_chain(
        ctx.ratio, ctx.inter, ctx.areas, ctx.widths, ctx.heights, ctx.probs.reshape(-1),
        ctx.omega, sims, codes, weights, params, np.asarray(labels, dtype=np.int64),
        np.asarray(temperatures, dtype=np.float64), int(steps_per_temp),
        np.uint64(int(seed) & ((1 << 64) - 1)), np.asarray(start, dtype=np.int64),
        trace, best, final, counts,
    )  # fmt: skip
    labels = np.asarray(labels, dtype=np.int64)
    return sampler.ChainResult(
        best_entries=(best * N_LABELS + labels[best]).tolist(),
        best_energy=float(best_e),
        final_entries=(final * N_LABELS + labels[final]).tolist(),
        trace=trace,
        proposed={"exchange": int(counts[0])},
        accepted={"exchange": int(counts[1])},
        seconds=time.perf_counter() - t0,
        backend="fast",
    )


def run_chain(
    ctx: EnergyContext,
    terms: Sequence[EnergyTerm],
    labels: np.ndarray,
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: Sequence[int],
    backend: str = "auto",
) -> sampler.ChainResult:
    """Anneal at K = len(start) (rectangle indices of ``ctx``); best state seen."""
    if backend == "fast" and not fast_ok(terms):
        raise ConfigError("optimizer.backend=fast: a term has no compiled twin (use auto)")
    fast = backend == "fast" or (backend == "auto" and fast_ok(terms))
    run = run_fast if fast else run_reference
    return run(ctx, terms, labels, temperatures, steps_per_temp, seed, start)


# --- the compiled loop: sampler._chain's exchange branch with fixed labels ---------------


@njit(cache=True)
def _fixed_k_chain(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp,  # noqa: ANN001, ANN202, C901, PLR0912, PLR0915
                   fixed, temps, steps, seed, start, trace, best, final, counts):  # fmt: skip
    n = areas.shape[0]
    n_t = codes.shape[0]
    n_g = sims.shape[0]
    st = np.zeros(1, dtype=np.uint64)
    st[0] = seed
    k = start.shape[0]
    cap = k + 2
    rects = np.zeros(cap, dtype=np.int64)
    labs = np.zeros(cap, dtype=np.int64)
    n_rects = np.zeros(cap, dtype=np.int64)
    n_labs = np.zeros(cap, dtype=np.int64)
    slot_of = np.full(n, -1, dtype=np.int64)
    adj = np.zeros((n_g, cap), dtype=np.uint64)
    n_adj = np.zeros((n_g, cap), dtype=np.uint64)
    members = np.zeros((n_g, cap), dtype=np.int64)
    starts = np.zeros((n_g, cap + 1), dtype=np.int64)
    n_m = np.zeros(n_g, dtype=np.int64)
    use_g = np.zeros(n_g, dtype=np.bool_)
    c = np.zeros((n_t, 3))
    nc = np.zeros((n_t, 3))
    vals = np.zeros(n_t)
    dts = np.zeros(n_t)
    one = np.uint64(1)
    for i in range(k):
        rects[i] = start[i]
        labs[i] = fixed[start[i]]
        slot_of[rects[i]] = i
    early_ok = True
    for t in range(n_t):
        if codes[t] >= 4:
            use_g[int(tp[t, 0])] = True
            early_ok = early_ok and tw[t] >= 0
    for g in range(n_g):
        if use_g[g]:
            for i in range(k):
                msk = np.uint64(0)
                for j in range(k):
                    if sims[g, rects[i], rects[j]]:
                        msk |= one << np.uint64(j)
                adj[g, i] = msk
            n_m[g] = clusters(adj[g], k, members[g], starts[g])
    energy = 0.0
    for t in range(n_t):
        code = codes[t]
        if code == 0:
            for i in range(k):
                c[t, 0] += areas[rects[i]]
                if tp[t, 0] != 0.0:
                    c[t, 1] += _row(inter, rects[i], rects, i, -1, 0.0)[0]
        elif code == 1:
            for i in range(k):
                a, b = _row(ratio, rects[i], rects, i, -1, tp[t, 1])
                c[t, 1] += a
                c[t, 2] += b
        elif code == 2:
            for i in range(k):
                c[t, 1] += 1.0 - probs[rects[i] * 3 + labs[i]]
        elif code >= 4:
            g = int(tp[t, 0])
            c[t, 0] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], rects, labs,
                                  widths, heights)  # fmt: skip
        vals[t] = _term_value(code, tp[t], c[t, 0], c[t, 1], c[t, 2], k, omega)
        energy += tw[t] * vals[t]
    best_e = energy
    for i in range(k):
        best[i] = rects[i]
    for ti in range(temps.shape[0]):
        temp = temps[ti]
        for _ in range(steps):
            _rand(st)  # the mixture pick of sampler.step (one kernel): keeps the draw order
            counts[0] += 1
            slot = _randint(st, k)
            if k >= n:
                continue
            if 2 * k <= n:
                while True:
                    new_r = _randint(st, n)
                    if slot_of[new_r] < 0:
                        break
            else:
                m = _randint(st, n - k)
                new_r = -1
                for r in range(n):
                    if slot_of[r] < 0:
                        if m == 0:
                            new_r = r
                            break
                        m -= 1
            new_l = fixed[new_r]
            u = _rand(st)
            bound = 0.0
            for t in range(n_t):
                code = codes[t]
                if code >= 4:
                    bound -= tw[t] * vals[t]  # a tree term cannot fall below 0
                    continue
                a0, a1, a2 = c[t, 0], c[t, 1], c[t, 2]
                if code == 0:
                    a0 += areas[new_r] - areas[rects[slot]]
                    if tp[t, 0] != 0.0:
                        a1 += _pair_change(inter, 2, slot, new_r, rects, k, 0.0)[0]
                elif code == 1:
                    da, db = _pair_change(ratio, 2, slot, new_r, rects, k, tp[t, 1])
                    a1 += da
                    a2 += db
                elif code == 2:
                    a1 += probs[rects[slot] * 3 + labs[slot]] - probs[new_r * 3 + new_l]
                nc[t, 0], nc[t, 1], nc[t, 2] = a0, a1, a2
                dts[t] = _term_value(code, tp[t], a0, a1, a2, k, omega) - vals[t]
                bound += tw[t] * dts[t]
            if early_ok:
                la_max = -bound / temp
                if la_max < 0.0 and u >= math.exp(la_max):
                    continue
            if use_g.any():
                for g in range(n_g):
                    if use_g[g]:
                        _candidate_links(sims[g], adj[g], n_adj[g], 2, slot, new_r, rects, k)
                for i in range(k):
                    n_rects[i] = rects[i]
                    n_labs[i] = labs[i]
                n_rects[slot] = new_r
                n_labs[slot] = new_l
                for g in range(n_g):
                    if use_g[g]:
                        n_m[g] = clusters(n_adj[g], k, members[g], starts[g])
            for t in range(n_t):
                code = codes[t]
                if code >= 4:
                    g = int(tp[t, 0])
                    nc[t, 0] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], n_rects,
                                           n_labs, widths, heights)  # fmt: skip
                    dts[t] = nc[t, 0] - vals[t]
            d_e = 0.0
            for t in range(n_t):
                d_e += tw[t] * dts[t]
            log_a = -d_e / temp
            if not (log_a >= 0.0 or u < math.exp(log_a)):
                continue
            counts[1] += 1
            for t in range(n_t):
                c[t, 0], c[t, 1], c[t, 2] = nc[t, 0], nc[t, 1], nc[t, 2]
                vals[t] = _term_value(codes[t], tp[t], nc[t, 0], nc[t, 1], nc[t, 2], k, omega)
            for g in range(n_g):
                if use_g[g]:
                    for i in range(k):
                        adj[g, i] = n_adj[g, i]
            slot_of[rects[slot]] = -1
            rects[slot] = new_r
            labs[slot] = new_l
            slot_of[new_r] = slot
            energy += d_e
            if energy < best_e:
                best_e = energy
                for i in range(k):
                    best[i] = rects[i]
        trace[ti] = energy
    for i in range(k):
        final[i] = rects[i]
    return best_e
