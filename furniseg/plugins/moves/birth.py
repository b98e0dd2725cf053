"""Birth move (paper Eq. 13-15)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from furniseg.core.energy import EnergyContext, Move, MoveKernel, SplitMix64, State, draw_free_rect
from furniseg.core.kernel import CompiledMove
from furniseg.core.registry import MOVES
from furniseg.core.sampler_kernel import draw_free, randint
from furniseg.core.types import N_LABELS


@MOVES.register("birth")
class Birth(MoveKernel):
    """Add one entry, drawn uniformly among the B(S) = 3 (N - k) entries whose rectangle is
    not in the state (N rectangles in the pool, k in the state).

    Proposal ratio (Jacobian 1): q_D(S | S*) / q_B(S* | S) = (1 / (k + 1)) / (1 / B(S))
    = 3 (N - k) / (k + 1). With the pool counted in entries (3N of them) this is the
    release's (N_e - k) / (k + 1) restricted to entries of free rectangles; the paper's
    Eq. 15 prints (N - k) / k, which is off by one in the denominator (the reverse death
    chooses among the k + 1 elements of S*).
    """

    reverse = "death"

    def __init__(self) -> None:
        pass

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        k = state.k
        if k >= min(ctx.n_rects, ctx.max_elements):
            return None
        r = draw_free_rect(rng, ctx, state)
        label = rng.integers(N_LABELS)
        log_q = math.log(N_LABELS * (ctx.n_rects - k)) - math.log(k + 1)
        return Move("birth", add=r * N_LABELS + label, log_q=log_q, reverse=self.reverse)

    def fast_spec(self) -> tuple[CompiledMove, tuple[float, ...]]:
        return (COMPILED, ())


@njit(cache=True)
def birth_propose(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par):  # noqa: ANN001, ANN201
    """The compiled twin of :meth:`Birth.propose` (``furniseg.core.kernel``)."""
    if k >= min(n, max_k):
        return False, 0, -1, -1, -1, 0.0
    new_r = draw_free(st, n, slot_of)
    new_l = randint(st, 3)
    return True, 0, -1, new_r, new_l, np.log(3 * (n - k)) - np.log(k + 1)


COMPILED = CompiledMove(propose=birth_propose)
