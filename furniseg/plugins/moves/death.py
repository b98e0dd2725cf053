"""Death move (paper Eq. 16-17)."""

from __future__ import annotations

import math

from furniseg.core.energy import EnergyContext, Move, MoveKernel, SplitMix64, State
from furniseg.core.registry import MOVES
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

    def fast_spec(self) -> tuple[int, tuple[float, ...]]:
        return (1, ())
