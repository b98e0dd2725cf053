"""A third-party energy term and move kernel, each with its compiled twin beside it
(registered on import; the compiled chain of ``furniseg.core.kernel`` calls the twins)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, MoveKernel, SplitMix64, State
from furniseg.core.kernel import CompiledMove, CompiledTerm
from furniseg.core.registry import ENERGY, MOVES
from furniseg.core.sampler_kernel import randint


@ENERGY.register("toy_squareness")
class Squareness(EnergyTerm):
    """Mean |log(w / h)| of the elements (0 for squares). Cache: (K, sum)."""

    def __init__(self) -> None:
        pass

    def _f(self, ctx: EnergyContext, r: int) -> float:
        return abs(math.log(max(ctx.widths[r], 1e-9) / max(ctx.heights[r], 1e-9)))

    def total(self, ctx: EnergyContext, state: State) -> float:
        rects = state.rects()
        return float(sum(self._f(ctx, int(r)) for r in rects) / len(rects)) if len(rects) else 0.0

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED_TERM, ())


@njit(cache=True)
def _f(widths, heights, r):  # noqa: ANN001, ANN202
    return abs(np.log(max(widths[r], 1e-9) / max(heights[r], 1e-9)))


@njit(cache=True)
def squareness_init(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, cs, t):  # noqa: ANN001, ANN201, E501
    for i in range(k):
        cs[t, 0] += _f(widths, heights, rects[i])


@njit(cache=True)
def squareness_change(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k,  # noqa: ANN001, ANN201
                      kind, slot, new_r, new_l, cs, t):  # fmt: skip
    a0 = cs[t, 0]
    if kind != 0:
        a0 -= _f(widths, heights, rects[slot])
    if kind != 1:
        a0 += _f(widths, heights, new_r)
    cs[t, 3], cs[t, 4], cs[t, 5] = a0, cs[t, 1], cs[t, 2]


@njit(cache=True)
def squareness_value(par, a0, a1, a2, k, omega):  # noqa: ANN001, ANN201
    return a0 / k if k > 0 else 0.0


COMPILED_TERM = CompiledTerm(value=squareness_value, init=squareness_init, change=squareness_change)


@MOVES.register("toy_relabel")
class Relabel(MoveKernel):
    """Give one element (uniform) one of its two other labels (uniform); symmetric."""

    reverse = "toy_relabel"

    def __init__(self) -> None:
        pass

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        slot = rng.integers(state.k)
        old = state.entries[slot]
        label = (old % 3 + 1 + rng.integers(2)) % 3
        return Move("exchange", slot=slot, add=(old // 3) * 3 + label, reverse=self.reverse)

    def fast_spec(self) -> tuple[CompiledMove, tuple[float, ...]]:
        return (COMPILED_MOVE, ())


@njit(cache=True)
def relabel_propose(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par):  # noqa: ANN001, ANN201, E501
    slot = randint(st, k)
    return True, 2, slot, rects[slot], (labs[slot] + 1 + randint(st, 2)) % 3, 0.0


COMPILED_MOVE = CompiledMove(propose=relabel_propose)
