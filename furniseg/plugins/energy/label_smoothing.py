"""Label smoothing energy E_ls (paper Eq. 9) over the modularity tree."""

from __future__ import annotations

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, State
from furniseg.core.kernel import CompiledTerm
from furniseg.core.modularity import label_disagreement, label_disagreement_fast, leaf_clusters
from furniseg.core.registry import ENERGY


@ENERGY.register("label_smoothing")
class LabelSmoothing(EnergyTerm):
    """E_ls = (1/M) sum_{n in Γ} 1/C(C_n, 2) sum_{leaf siblings c1, c2 of n} [l(c1) != l(c2)]
    (Eq. 9), with Γ the modularity tree of ``furniseg.core.modularity`` built with ``tol``
    px. In [0, 1]; 0 when every cluster of same-shaped elements has a single label."""

    def __init__(self, tol: float = 10.0) -> None:
        self.tol = tol

    def total(self, ctx: EnergyContext, state: State) -> float:
        rects = state.rects()
        clusters = leaf_clusters(ctx.widths[rects], ctx.heights[rects], self.tol)
        return label_disagreement(clusters, state.labels())

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED, (float(self.tol),))


@njit(cache=True)
def label_smoothing_value(par, members, starts, m, rects, labs, widths, heights):  # noqa: ANN001, ANN201
    """The compiled twin (``furniseg.core.kernel``), over the state's leaf clusters."""
    return label_disagreement_fast(members, starts, m, labs)


COMPILED = CompiledTerm(value=label_smoothing_value, tree=True)
