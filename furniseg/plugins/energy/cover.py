"""Cover energy E_c (paper Eq. 6)."""

from __future__ import annotations

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State, pair_change, pair_sum
from furniseg.core.kernel import CompiledTerm
from furniseg.core.registry import ENERGY
from furniseg.core.sampler_kernel import pair_delta, row_sum
from furniseg.core.types import N_LABELS


@ENERGY.register("cover")
class Cover(EnergyTerm):
    """E_c = 1 - (sum_k |r_k| - overlap_factor * sum_{k<j} |r_k ∩ r_j|) / Ω   (Eq. 6).

    The paper writes the union minus the pairwise overlaps; the union is not additive, so
    this keeps inclusion-exclusion to second order: ``overlap_factor = 1`` counts the
    union exactly when no three rectangles overlap, ``2`` is the paper's "union minus
    overlaps" (area covered exactly once), ``0`` (default) is the release's
    ``1 - sum area / Ω`` -- there the overlap term and its hard penalty keep overlaps small
    anyway. The constant 1 only shifts the energy so that an empty front costs 1.
    """

    def __init__(self, overlap_factor: float = 0.0) -> None:
        self.overlap_factor = overlap_factor

    def total(self, ctx: EnergyContext, state: State) -> float:
        area = float(ctx.areas[state.rects()].sum())
        inter = pair_sum(ctx, state, ctx.inter) if self.overlap_factor else 0.0
        return 1.0 - (area - self.overlap_factor * inter) / ctx.omega

    def init_cache(self, ctx: EnergyContext, state: State) -> tuple[float, float]:
        area = float(ctx.areas[state.rects()].sum())
        inter = pair_sum(ctx, state, ctx.inter) if self.overlap_factor else 0.0
        return (area, inter)

    def next_cache(self, ctx: EnergyContext, state: State, move: Move) -> tuple[float, float]:
        area, inter = self._cache(ctx, state)
        if move.kind != "birth":
            area -= ctx.areas[state.entries[move.slot] // N_LABELS]
        if move.kind != "death":
            area += ctx.areas[move.add // N_LABELS]
        if self.overlap_factor:
            inter += pair_change(ctx, state, move, ctx.inter)
        return (float(area), float(inter))

    def value(self, ctx: EnergyContext, cache: tuple[float, float]) -> float:
        return 1.0 - (cache[0] - self.overlap_factor * cache[1]) / ctx.omega

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED, (float(self.overlap_factor),))


# --- the compiled twin (``furniseg.core.kernel``): sums (area, intersections) ---------------


@njit(cache=True)
def cover_init(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, cs, t):  # noqa: ANN001, ANN201
    for i in range(k):
        cs[t, 0] += areas[rects[i]]
        if par[0] != 0.0:
            cs[t, 1] += row_sum(inter, rects[i], rects, i, -1, 0.0)[0]


@njit(cache=True)
def cover_change(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k,  # noqa: ANN001, ANN201
                 kind, slot, new_r, new_l, cs, t):  # fmt: skip
    a0, a1 = cs[t, 0], cs[t, 1]
    if kind != 0:
        a0 -= areas[rects[slot]]
    if kind != 1:
        a0 += areas[new_r]
    if par[0] != 0.0:
        a1 += pair_delta(inter, kind, slot, new_r, rects, k, 0.0)[0]
    cs[t, 3], cs[t, 4], cs[t, 5] = a0, a1, cs[t, 2]


@njit(cache=True)
def cover_value(par, a0, a1, a2, k, omega):  # noqa: ANN001, ANN201
    return 1.0 - (a0 - par[0] * a1) / omega


COMPILED = CompiledTerm(value=cover_value, init=cover_init, change=cover_change)
