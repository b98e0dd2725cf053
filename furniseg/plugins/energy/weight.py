"""Rectangle weight energy E_w (paper Eq. 8)."""

from __future__ import annotations

from typing import Literal

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State
from furniseg.core.kernel import CompiledTerm
from furniseg.core.registry import ENERGY


@ENERGY.register("weight")
class Weight(EnergyTerm):
    """E_w = (1/K) sum_k (1 - p(l_k | r_k, I))   (Eq. 8, ``form: mean``): the mean
    "unlikeliness" of the chosen entries.

    ``form: sum`` gives E_w = sum_k (offset - w_k) instead: every element pays ``offset``
    and earns its weight, so an element is worth adding exactly when its weight exceeds
    ``offset`` (plus whatever the other terms say). The mean form is scale-free in K: a
    mediocre element lowers the mean of a poor state and barely moves that of a good one,
    so on real pools it cannot say "this rectangle is not an element" -- with weights that
    carry objectness, the summed form can (measured in ``benchmarks/bench_pipeline.py``).
    Cache: (K, sum of 1 - w)."""

    def __init__(self, form: Literal["mean", "sum"] = "mean", offset: float = 0.5) -> None:
        self.form = form
        self.offset = offset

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
        if self.form == "sum":
            return s - (1.0 - self.offset) * k
        return s / k if k > 0 else 0.0

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED, (1.0 if self.form == "sum" else 0.0, float(self.offset)))


# --- the compiled twin (``furniseg.core.kernel``): sums (-, sum of 1 - w) --------------------


@njit(cache=True)
def weight_init(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, cs, t):  # noqa: ANN001, ANN201
    for i in range(k):
        cs[t, 1] += 1.0 - probs[rects[i] * 3 + labs[i]]


@njit(cache=True)
def weight_change(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k,  # noqa: ANN001, ANN201
                  kind, slot, new_r, new_l, cs, t):  # fmt: skip
    a1 = cs[t, 1]
    if kind != 0:
        a1 -= 1.0 - probs[rects[slot] * 3 + labs[slot]]
    if kind != 1:
        a1 += 1.0 - probs[new_r * 3 + new_l]
    cs[t, 3], cs[t, 4], cs[t, 5] = cs[t, 0], a1, cs[t, 2]


@njit(cache=True)
def weight_value(par, a0, a1, a2, k, omega):  # noqa: ANN001, ANN201
    if par[0] > 0.5:  # summed form: sum_k (offset - w_k) = a1 - (1 - offset) k
        return a1 - (1.0 - par[1]) * k
    return a1 / k if k > 0 else 0.0


COMPILED = CompiledTerm(value=weight_value, init=weight_init, change=weight_change)
