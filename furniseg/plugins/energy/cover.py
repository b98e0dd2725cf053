"""Cover energy E_c (paper Eq. 6)."""

from __future__ import annotations

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State, pair_change, pair_sum
from furniseg.core.registry import ENERGY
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

    def fast_spec(self, ctx: EnergyContext) -> tuple[int, tuple[float, ...]]:
        return (0, (float(self.overlap_factor),))
