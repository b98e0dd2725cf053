"""``objectness=none``: no objectness stage (the weighting's own, if any, is kept)."""

from __future__ import annotations

import numpy as np

from furniseg.core.interfaces import Objectness
from furniseg.core.registry import OBJECTNESS
from furniseg.core.types import EdgeMap, Front


@OBJECTNESS.register("none")
class NoObjectness(Objectness):
    """Leaves ``WeightedPool.objectness`` as the weighting made it: the paper's weights."""

    def __init__(self) -> None:
        pass

    def score(self, front: Front, edges: EdgeMap, boxes: np.ndarray) -> None:
        return None
