"""Death move (paper Eq. 16-17)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from furniseg.core.energy import EnergyContext, Move, MoveKernel, SplitMix64, State
from furniseg.core.kernel import CompiledMove
from furniseg.core.registry import MOVES
from furniseg.core.sampler_kernel import randint
from furniseg.core.types import N_LABELS


@MOVES.register("death")
class Death(MoveKernel):
    """Remove one element, uniformly among the k in the state; the reverse of birth.

    Proposal ratio: q_B(S | S*) / q_D(S* | S) = (1 / B(S*)) / (1 / k) = k / (3 (N - k + 1)),
    since S* has k - 1 elements and so 3 (N - k + 1) free entries. (The paper's Eq. 17 has
    k / (N - k).) One-element states have no death: the state space excludes the empty set.
    """

    reverse = "birth"

    def __init__(self) -> None:
        pass

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        k = state.k
        if k <= 1:
            return None
        slot = rng.integers(k)
        log_q = math.log(k) - math.log(N_LABELS * (ctx.n_rects - k + 1))
        return Move("death", slot=slot, log_q=log_q, reverse=self.reverse)

    def fast_spec(self) -> tuple[CompiledMove, tuple[float, ...]]:
        return (COMPILED, ())


@njit(cache=True)
def death_propose(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par):  # noqa: ANN001, ANN201
    """The compiled twin of :meth:`Death.propose` (``furniseg.core.kernel``)."""
    if k <= 1:
        return False, 1, -1, -1, -1, 0.0
    slot = randint(st, k)
    return True, 1, slot, -1, -1, np.log(k) - np.log(3 * (n - k + 1))


COMPILED = CompiledMove(propose=death_propose)
