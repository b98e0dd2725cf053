"""Rectangle weight energy E_w (paper Eq. 8)."""

from __future__ import annotations

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State
from furniseg.core.registry import ENERGY_TERMS


@ENERGY_TERMS.register("weight")
class Weight(EnergyTerm):
    """E_w = (1/K) sum_k (1 - p(l_k | r_k, I))   (Eq. 8): the mean "unlikeliness" of the
    chosen labels. Cache: (K, sum of 1 - p)."""

    def __init__(self) -> None:
        pass

    def init_cache(self, ctx: EnergyContext, state: State) -> tuple[int, float]:
        return (state.k, float(sum(1.0 - ctx.weight(e) for e in state.entries)))

    def total(self, ctx: EnergyContext, state: State) -> float:
        return self.value(ctx, self.init_cache(ctx, state))

    def next_cache(self, ctx: EnergyContext, state: State, move: Move) -> tuple[int, float]:
        k, s = self._cache(ctx, state)
        if move.kind != "birth":
            s -= 1.0 - ctx.weight(state.entries[move.slot])
            k -= 1
        if move.kind != "death":
            s += 1.0 - ctx.weight(move.add)
            k += 1
        return (k, float(s))

    def value(self, ctx: EnergyContext, cache: tuple[int, float]) -> float:
        k, s = cache
        return s / k if k > 0 else 0.0

    def fast_spec(self, ctx: EnergyContext) -> tuple[int, tuple[float, ...]]:
        return (2, ())
