"""Simulated annealing at a fixed number of elements K, the chain of the baseline [26].

The only move is an exchange of one element for a rectangle not in the state (symmetric,
so the acceptance is min(1, (π(S*)/π(S))^(1/T)), paper Eq. 19). Labels are not sampled:
each rectangle carries a fixed label (the argmax of the weighting, as in [26]), so an
entry is ``r * 3 + label[r]``. The energy is the caller's list of terms.

Two paths run the same chain, draw for draw (one uniform for the mixture pick, as
``furniseg.core.sampler.step`` does, then the slot, the rectangle, the acceptance
uniform): :func:`run_reference` over the term objects with
``furniseg.core.sampler.run_reference`` and a :class:`FixedLabelExchange` kernel, and
:func:`run_fast`, one compiled loop built from the rjMCMC kernel's public pieces
(``sampler_kernel.init_caches`` / ``price_move`` / ``accept_move``).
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
    from furniseg.core.sampler_kernel import (
        accept_move,
        frozen_stop,
        init_caches,
        new_work,
        price_move,
        rand,
        randint,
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
    patience: int = 0,
) -> sampler.ChainResult:
    """The readable chain: the sampler's own loop with the exchange-only kernel."""
    entries = [int(r) * N_LABELS + int(labels[r]) for r in start]
    res = sampler.run_reference(
        ctx, list(terms), [FixedLabelExchange(labels)], temperatures, steps_per_temp, seed,
        entries, patience=patience,
    )  # fmt: skip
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
    patience: int = 0,
) -> sampler.ChainResult:
    """The same chain as :func:`run_reference`, compiled."""
    codes, weights, params, sims = sampler.pack_terms(ctx, terms)
    k = len(start)
    trace = np.zeros(len(temperatures))
    best = np.zeros(k, dtype=np.int64)
    final = np.zeros(k, dtype=np.int64)
    counts = np.zeros(3, dtype=np.int64)
    t0 = time.perf_counter()
    best_e = _fixed_k_chain(
        *sampler.kernel_tables(ctx, sims), codes, weights, params,
        np.asarray(labels, dtype=np.int64), np.asarray(temperatures, dtype=np.float64),
        int(steps_per_temp), np.uint64(int(seed) & ((1 << 64) - 1)),
        np.asarray(start, dtype=np.int64), int(patience), trace, best, final, counts,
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
        temps_run=int(counts[2]),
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
    patience: int = 0,
) -> sampler.ChainResult:
    """Anneal at K = len(start) (rectangle indices of ``ctx``); best state seen."""
    if backend == "fast" and not fast_ok(terms):
        raise ConfigError("optimizer.backend=fast: a term has no compiled twin (use auto)")
    fast = backend == "fast" or (backend == "auto" and fast_ok(terms))
    run = run_fast if fast else run_reference
    return run(ctx, terms, labels, temperatures, steps_per_temp, seed, start, patience)


# --- the compiled loop: the rjMCMC kernel's exchange with fixed labels --------------------


@njit(cache=True)
def _fixed_k_chain(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp,  # noqa: ANN001, ANN202
                   fixed, temps, steps, seed, start, patience, trace, best, final, counts):  # fmt: skip
    """counts = (proposed, accepted, temperatures run); ``patience`` as ``sampler.Schedule``."""
    n = areas.shape[0]
    st = np.zeros(1, dtype=np.uint64)
    st[0] = seed
    k = start.shape[0]
    rects, labs, cand, slot_of, cs, adj, n_adj, members, starts, n_m, use_g = new_work(
        n, codes.shape[0], sims.shape[0], k + 2
    )
    for i in range(k):
        rects[i] = start[i]
        labs[i] = fixed[start[i]]
        slot_of[rects[i]] = i
    energy, early_ok = init_caches(ratio, inter, areas, widths, heights, probs, omega, sims,
                                   codes, tw, tp, rects, labs, k, cs, adj, members, starts,
                                   n_m, use_g)  # fmt: skip
    best_e = energy
    for i in range(k):
        best[i] = rects[i]
    n_temps = temps.shape[0]
    still = 0
    ti = 0
    while ti < n_temps:
        temp = temps[ti]
        best_before = best_e
        for _ in range(steps):
            rand(st)  # the mixture pick of sampler.step (one kernel): keeps the draw order
            counts[0] += 1
            slot = randint(st, k)
            if k >= n:
                continue
            if 2 * k <= n:
                while True:
                    new_r = randint(st, n)
                    if slot_of[new_r] < 0:
                        break
            else:
                m = randint(st, n - k)
                new_r = -1
                for r in range(n):
                    if slot_of[r] < 0:
                        if m == 0:
                            new_r = r
                            break
                        m -= 1
            new_l = fixed[new_r]
            u = rand(st)
            d_e = price_move(ratio, inter, areas, widths, heights, probs, omega, sims, codes,
                             tw, tp, rects, labs, k, 2, slot, new_r, new_l, cand, cs, adj,
                             n_adj, members, starts, n_m, use_g, early_ok, 0.0, temp,
                             u)  # fmt: skip
            log_a = -d_e / temp
            if not (log_a >= 0.0 or u < math.exp(log_a)):
                continue
            counts[1] += 1
            accept_move(omega, codes, tp, rects, labs, slot_of, cs, adj, n_adj, use_g, k, 2,
                        slot, new_r, new_l)  # fmt: skip
            energy += d_e
            if energy < best_e:
                best_e = energy
                for i in range(k):
                    best[i] = rects[i]
        still, last = frozen_stop(still, best_e < best_before, patience, ti, n_temps)
        if last == n_temps:
            counts[2] = ti + 1
        for tj in range(ti, last):
            trace[tj] = energy
        ti = last
    for i in range(k):
        final[i] = rects[i]
    return best_e
