"""Overlap energy E_o (paper Eq. 7) with the release's hard overlap penalty."""

from __future__ import annotations

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State, pair_change, pair_sum
from furniseg.core.kernel import CompiledTerm
from furniseg.core.registry import ENERGY
from furniseg.core.sampler_kernel import pair_delta, row_sum


@ENERGY.register("overlap")
class Overlap(EnergyTerm):
    """E_o = 1 / (λ_o C(K,2)) sum_{k<j} |r_j ∩ r_k| / min(|r_j|, |r_k|)
    + hard_penalty * #{pairs overlapping more than hard_threshold of the smaller area}  (Eq. 7).

    The first part is the paper's (0 for K < 2). The second is the release's barrier: there
    a state with such pairs gets E = 1000 x (number of pairs) *instead of* the whole
    energy; here it is added, which keeps every term separable (exact deltas) and differs
    from the release only by the O(1) rest of the energy next to 1000. ``hard_penalty = 0``
    gives the paper's term alone.
    """

    def __init__(
        self,
        lambda_o: float = 0.15,
        hard_threshold: float = 0.15,
        hard_penalty: float = 1000.0,
    ) -> None:
        self.lambda_o = lambda_o
        self.hard_threshold = hard_threshold
        self.hard_penalty = hard_penalty

    def init_cache(self, ctx: EnergyContext, state: State) -> tuple[int, float, float]:
        soft = pair_sum(ctx, state, ctx.ratio)
        bad = pair_sum(ctx, state, ctx.ratio, above=self.hard_threshold)
        return (state.k, soft, bad)

    def total(self, ctx: EnergyContext, state: State) -> float:
        return self.value(ctx, self.init_cache(ctx, state))

    def next_cache(self, ctx: EnergyContext, state: State, move: Move) -> tuple[int, float, float]:
        k, soft, bad = self._cache(ctx, state)
        k += {"birth": 1, "death": -1}.get(move.kind, 0)
        soft += pair_change(ctx, state, move, ctx.ratio)
        bad += pair_change(ctx, state, move, ctx.ratio, above=self.hard_threshold)
        return (k, float(soft), float(bad))

    def value(self, ctx: EnergyContext, cache: tuple[int, float, float]) -> float:
        k, soft, bad = cache
        pairs = k * (k - 1) / 2
        return (soft / (self.lambda_o * pairs) if pairs > 0 else 0.0) + self.hard_penalty * bad

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        par = (float(self.lambda_o), float(self.hard_threshold), float(self.hard_penalty))
        return (COMPILED, par)


# --- the compiled twin (``furniseg.core.kernel``): sums (-, soft ratios, hard pairs) --------


@njit(cache=True)
def overlap_init(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, cs, t):  # noqa: ANN001, ANN201
    for i in range(k):
        a, b = row_sum(ratio, rects[i], rects, i, -1, par[1])
        cs[t, 1] += a
        cs[t, 2] += b


@njit(cache=True)
def overlap_change(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k,  # noqa: ANN001, ANN201
                   kind, slot, new_r, new_l, cs, t):  # fmt: skip
    da, db = pair_delta(ratio, kind, slot, new_r, rects, k, par[1])
    cs[t, 3], cs[t, 4], cs[t, 5] = cs[t, 0], cs[t, 1] + da, cs[t, 2] + db


@njit(cache=True)
def overlap_value(par, a0, a1, a2, k, omega):  # noqa: ANN001, ANN201
    pairs = k * (k - 1) / 2
    soft = a1 / (par[0] * pairs) if pairs > 0 else 0.0
    return soft + par[2] * a2


COMPILED = CompiledTerm(value=overlap_value, init=overlap_init, change=overlap_change)
