"""Base classes of the plugin kinds: the method each stage calls, nothing else.

Subclassing is optional (duck typing works), but the base classes document the contract
and give the defaults. See ``furniseg.core.registry`` for the construction rules.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from furniseg.core.types import EdgeMap, Front, Lines, ProposalPool, Sample, Selection, WeightedPool


class Plugin:
    """Common behaviour: ``fit`` is a no-op, state save/restore for trained models."""

    def fit(self, fronts: Sequence[Front]) -> Plugin:
        return self

    def get_state(self) -> dict[str, Any]:
        """Learned state (attributes ending in ``_``) for saving a trained model."""
        return {k: v for k, v in vars(self).items() if k.endswith("_") and not k.startswith("_")}

    def set_state(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            setattr(self, k, v)

    def __repr__(self) -> str:
        params = {
            k: v for k, v in vars(self).items() if not k.endswith("_") and not k.startswith("_")
        }
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in params.items())})"


class Dataset(Plugin):
    def load(self) -> list[Sample]:
        raise NotImplementedError


class EdgeDetector(Plugin):
    def detect(self, front: Front) -> EdgeMap:
        raise NotImplementedError


class LineDetector(Plugin):
    def detect(self, front: Front, edges: EdgeMap) -> Lines:
        raise NotImplementedError


class Proposer(Plugin):
    def propose(self, front: Front, edges: EdgeMap, lines: Lines) -> ProposalPool:
        raise NotImplementedError


class Augmenter(Plugin):
    def augment(self, front: Front, edges: EdgeMap, pool: ProposalPool) -> ProposalPool:
        raise NotImplementedError


class WeightingModel(Plugin):
    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        """Label distribution p(l | r, I) for each box (front pixels), rows summing to 1."""
        raise NotImplementedError


class Optimizer(Plugin):
    def select(
        self,
        pool: WeightedPool,
        terms: Sequence[Any],
        moves: Sequence[Any],
        seed: int,
    ) -> Selection:
        """Choose entries of ``pool`` minimising ``sum(term.weight * term.total(state))``.
        ``moves`` are built move kernels, each with a mixture ``.weight``."""
        raise NotImplementedError
