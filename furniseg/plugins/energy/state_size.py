"""State size energy E_s (paper Eq. 11)."""

from __future__ import annotations

from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, Move, State
from furniseg.core.kernel import CompiledTerm
from furniseg.core.registry import ENERGY


@ENERGY.register("state_size")
class StateSize(EnergyTerm):
    """E_s = -K / D + single_penalty * [K = 1]   (Eq. 11).

    The paper's D is the pool size N (``divisor: null``), which makes the term vanish for
    pools of hundreds of rectangles; the release uses D = 10 and adds 0.25 to one-element
    states (its constant +1 is dropped: constants do not change the chain). A negative
    D turns the reward into a small cost +K/|D| per element. Defaults are the release's;
    ``conf/energy/full.yaml`` holds the setting measured on real pools (README section).
    """

    def __init__(self, divisor: float | None = 10.0, single_penalty: float = 0.25) -> None:
        self.divisor = divisor
        self.single_penalty = single_penalty

    def _d(self, ctx: EnergyContext) -> float:
        return float(self.divisor) if self.divisor else float(max(ctx.n_rects, 1))

    def total(self, ctx: EnergyContext, state: State) -> float:
        return self.value(ctx, state.k)

    def init_cache(self, ctx: EnergyContext, state: State) -> int:
        return state.k

    def next_cache(self, ctx: EnergyContext, state: State, move: Move) -> int:
        return self._cache(ctx, state) + {"birth": 1, "death": -1}.get(move.kind, 0)

    def value(self, ctx: EnergyContext, cache: int) -> float:
        k = int(cache)
        return -k / self._d(ctx) + (self.single_penalty if k == 1 else 0.0)

    def fast_spec(self, ctx: EnergyContext) -> tuple[CompiledTerm, tuple[float, ...]]:
        return (COMPILED, (self._d(ctx), float(self.single_penalty)))


@njit(cache=True)
def state_size_value(par, a0, a1, a2, k, omega):  # noqa: ANN001, ANN201
    """The compiled twin (``furniseg.core.kernel``): a function of k alone."""
    return -k / par[0] + (par[1] if k == 1 else 0.0)


COMPILED = CompiledTerm(value=state_size_value)
