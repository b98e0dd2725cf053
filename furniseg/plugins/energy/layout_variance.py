"""Layout variance energy E_lv (paper Eq. 10) over the modularity tree."""

from __future__ import annotations

from typing import Literal

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, State
from furniseg.core.kernel import CompiledTerm
from furniseg.core.modularity import layout_spread, layout_spread_fast, leaf_clusters
from furniseg.core.registry import ENERGY


@ENERGY.register("layout_variance")
class LayoutVariance(EnergyTerm):
    """E_lv = (1/M) sum_{n in Γ} sum_{c in child(n)} (h(c) - h_m)^2 + (w(c) - w_m)^2 (Eq. 10).

    The paper leaves the unit open; in pixels the term would be O(10-100) and drown the
    others. ``scale``: ``front`` (default) measures w in front widths and h in front
    heights (resolution-independent, small: siblings differ by <= tol px by construction),
    ``tol`` in units of ``tol`` (each sibling's deviation O(1)), ``px`` as printed.
    """

    def __init__(self, tol: float = 10.0, scale: Literal["front", "tol", "px"] = "front") -> None:
        self.tol = tol
        self.scale = scale

    def units(self, ctx: EnergyContext) -> tuple[float, float]:
        if self.scale == "front":
            return float(ctx.front_size[1]), float(ctx.front_size[0])
        if self.scale == "tol":
            return float(self.tol), float(self.tol)
        return 1.0, 1.0

    def total(self, ctx: EnergyContext, state: State) -> float:
        rects = state.rects()
        w, h = ctx.widths[rects], ctx.heights[rects]
        clusters = leaf_clusters(w, h, self.tol)
        uw, uh = self.units(ctx)
        return layout_spread(clusters, w / uw, h / uh)

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED, (float(self.tol), *self.units(ctx)))


@njit(cache=True)
def layout_variance_value(par, members, starts, m, rects, labs, widths, heights):  # noqa: ANN001, ANN201
    """The compiled twin (``furniseg.core.kernel``): par = (tol, width unit, height unit)."""
    return layout_spread_fast(members, starts, m, rects, widths, heights, par[1], par[2])


COMPILED = CompiledTerm(value=layout_variance_value, tree=True)
