"""Simulated annealing at a fixed number of elements K, the chain of the baseline [26].

The only move is an exchange of one element for a rectangle not in the state (symmetric,
so the acceptance is min(1, (π(S*)/π(S))^(1/T)), paper Eq. 19). Labels are not sampled:
each rectangle carries a fixed label (the argmax of the weighting, as in [26]), so an
entry is ``r * 3 + label[r]``. The energy is the caller's list of terms.

Two paths run the same chain, draw for draw (one uniform for the mixture pick, as
``furniseg.core.sampler.step`` does, then the slot, the rectangle, the acceptance
uniform): :func:`run_reference` over the term objects with
``furniseg.core.sampler.run_reference`` and a :class:`FixedLabelExchange` kernel, and
:func:`run_fast`, the sampler's compiled chain (``furniseg.core.kernel``) with the
kernel's compiled twin as its only move.
The compiled path is used when every term has a compiled twin; otherwise the reference
path runs (``info["backend"]`` says which).
"""

from __future__ import annotations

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
from furniseg.core.kernel import CompiledMove
from furniseg.core.sampler_kernel import draw_free as draw_free_fast
from furniseg.core.sampler_kernel import randint
from furniseg.core.types import N_LABELS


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

    def fast_spec(self) -> tuple[CompiledMove, tuple[float, ...]]:
        return (COMPILED, ())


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
    return sampler.fast_supported(list(terms), [FixedLabelExchange(np.zeros(0, np.int64))])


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
    """The same chain as :func:`run_reference`, compiled: the sampler's composed chain with
    the compiled twin of :class:`FixedLabelExchange` as its only move."""
    labels = np.asarray(labels, dtype=np.int64)
    entries = [int(r) * N_LABELS + int(labels[r]) for r in start]
    return sampler.run_fast(
        ctx, list(terms), [FixedLabelExchange(labels)], temperatures, steps_per_temp, seed,
        entries, late_fraction=0.0, patience=patience, max_k=len(entries), labels_of=labels,
    )  # fmt: skip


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


# --- the compiled twin of FixedLabelExchange (``furniseg.core.kernel``) --------------------


@njit(cache=True)
def fixed_label_exchange_propose(
    st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par
):  # noqa: ANN001, ANN201, E501
    """As :meth:`FixedLabelExchange.propose` and :func:`draw_free`, draw for draw."""
    slot = randint(st, k)
    if k >= n:
        return False, 2, slot, -1, -1, 0.0
    if 2 * k <= n:
        new_r = draw_free_fast(st, n, slot_of)
    else:
        m = randint(st, n - k)
        new_r = -1
        for r in range(n):
            if slot_of[r] < 0:
                if m == 0:
                    new_r = r
                    break
                m -= 1
    return True, 2, slot, new_r, labels_of[new_r], 0.0


COMPILED = CompiledMove(propose=fixed_label_exchange_propose)
