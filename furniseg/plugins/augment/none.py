"""``augment=none``: the pool as proposed (the ablation without split/merge)."""

from __future__ import annotations

from furniseg.core.interfaces import Augmenter
from furniseg.core.registry import AUGMENT
from furniseg.core.types import EdgeMap, Front, ProposalPool


@AUGMENT.register("none")
class NoAugmentation(Augmenter):
    """Returns the proposer's pool unchanged."""

    def __init__(self) -> None:
        pass

    def augment(self, front: Front, edges: EdgeMap, pool: ProposalPool) -> ProposalPool:
        return pool
