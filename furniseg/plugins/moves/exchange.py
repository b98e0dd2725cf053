"""Exchange move (paper Eq. 18-19), including relabelling for joint label inference."""

from __future__ import annotations

from furniseg.core.energy import EnergyContext, Move, MoveKernel, SplitMix64, State, draw_free_rect
from furniseg.core.registry import MOVES
from furniseg.core.types import N_LABELS


@MOVES.register("exchange")
class Exchange(MoveKernel):
    """Replace one element (uniform among the k) by another entry.

    With probability ``p_relabel`` the replacement is the same rectangle with one of the two
    other labels (uniform); otherwise an entry of a rectangle not in the state (uniform
    among its 3 (N - k) entries). Both sub-proposals are symmetric -- the reverse picks the
    new element among the same k slots and the old entry among equally many candidates --
    so q(S | S*) / q(S* | S) = 1 and the acceptance is the tempered posterior ratio alone
    (Eq. 19). A uniform swap over ~3N entries would relabel only with probability 2/(3N),
    which is why relabelling gets its own share.
    """

    reverse = "exchange"

    def __init__(self, p_relabel: float = 0.25) -> None:
        self.p_relabel = p_relabel

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        k = state.k
        slot = rng.integers(k)
        old = state.entries[slot]
        if rng.random() < self.p_relabel:
            label = (old % N_LABELS + 1 + rng.integers(N_LABELS - 1)) % N_LABELS
            return Move(
                "exchange",
                slot=slot,
                add=(old // N_LABELS) * N_LABELS + label,
                reverse=self.reverse,
            )
        if k >= ctx.n_rects:
            return None
        r = draw_free_rect(rng, ctx, state)
        label = rng.integers(N_LABELS)
        return Move("exchange", slot=slot, add=r * N_LABELS + label, reverse=self.reverse)

    def fast_spec(self) -> tuple[int, tuple[float, ...]]:
        return (2, (float(self.p_relabel),))
