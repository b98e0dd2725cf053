"""Exchange move (paper Eq. 18-19), including relabelling for joint label inference."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from furniseg.core.energy import EnergyContext, Move, MoveKernel, SplitMix64, State, draw_free_rect
from furniseg.core.kernel import CompiledMove
from furniseg.core.registry import MOVES
from furniseg.core.sampler_kernel import draw_free, rand, randint
from furniseg.core.types import N_LABELS


@MOVES.register("exchange")
class Exchange(MoveKernel):
    """Replace one element (uniform among the k) by another entry (Eq. 18-19). Three
    sub-proposals, chosen with fixed probabilities, each reversible on its own:

    * ``p_relabel``: the same rectangle with one of the two other labels (uniform) --
      joint label inference; symmetric.
    * ``p_local``: a rectangle drawn uniformly from the neighbours N(q) of the replaced
      rectangle q (IoU >= ``local_iou``, a symmetric relation), any label; invalid if it is
      already in the state. Reverse: pick the same slot, draw q from N(r), so
      q(S | S*) / q(S* | S) = |N(q)| / |N(r)|. Data-driven: nudges an element onto a
      better-aligned or split/merged version of itself instead of a random rectangle.
    * the rest: a free rectangle uniformly (3 (N - k) entries both ways); symmetric.

    A uniform swap over ~3N entries alone would relabel with probability 2/(3N) and would
    mostly propose rectangles that overlap others (hard penalty), hence the two shares.
    ``p_relabel = p_local = 0`` is the paper's plain exchange.
    """

    reverse = "exchange"

    def __init__(
        self, p_relabel: float = 0.25, p_local: float = 0.5, local_iou: float = 0.3
    ) -> None:
        self.p_relabel = p_relabel
        self.p_local = p_local
        self.local_iou = local_iou

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        k = state.k
        slot = rng.integers(k)
        old = state.entries[slot]
        u = rng.random()
        if u < self.p_relabel:
            label = (old % N_LABELS + 1 + rng.integers(N_LABELS - 1)) % N_LABELS
            add = (old // N_LABELS) * N_LABELS + label
            return Move("exchange", slot=slot, add=add, reverse=self.reverse)
        if u < self.p_relabel + self.p_local:
            ptr, idx = ctx.neighbours(self.local_iou)
            q = old // N_LABELS
            n_q = int(ptr[q + 1] - ptr[q])
            if n_q == 0:
                return None
            r = int(idx[ptr[q] + rng.integers(n_q)])
            if state.slot_of_rect[r] >= 0:
                return None
            label = rng.integers(N_LABELS)
            log_q = math.log(n_q) - math.log(int(ptr[r + 1] - ptr[r]))
            return Move("exchange", slot=slot, add=r * N_LABELS + label, log_q=log_q,
                        reverse=self.reverse)  # fmt: skip
        if k >= ctx.n_rects:
            return None
        r = draw_free_rect(rng, ctx, state)
        label = rng.integers(N_LABELS)
        return Move("exchange", slot=slot, add=r * N_LABELS + label, reverse=self.reverse)

    def fast_spec(self) -> tuple[CompiledMove, tuple[float, ...]]:
        return (COMPILED, (float(self.p_relabel), float(self.p_local), float(self.local_iou)))


@njit(cache=True)
def exchange_propose(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par):  # noqa: ANN001, ANN201
    """The compiled twin of :meth:`Exchange.propose` (``furniseg.core.kernel``);
    par = (p_relabel, p_local, local_iou)."""
    slot = randint(st, k)
    uu = rand(st)
    if uu < par[0]:
        return True, 2, slot, rects[slot], (labs[slot] + 1 + randint(st, 2)) % 3, 0.0
    if uu < par[0] + par[1]:
        q = rects[slot]
        n_q = nb_ptr[q + 1] - nb_ptr[q]
        if n_q == 0:
            return False, 2, slot, -1, -1, 0.0
        new_r = nb_idx[nb_ptr[q] + randint(st, n_q)]
        if slot_of[new_r] >= 0:
            return False, 2, slot, -1, -1, 0.0
        new_l = randint(st, 3)
        return True, 2, slot, new_r, new_l, np.log(n_q) - np.log(nb_ptr[new_r + 1] - nb_ptr[new_r])
    if k >= n:
        return False, 2, slot, -1, -1, 0.0
    new_r = draw_free(st, n, slot_of)
    new_l = randint(st, 3)
    return True, 2, slot, new_r, new_l, 0.0


COMPILED = CompiledMove(propose=exchange_propose, neighbours=2)
