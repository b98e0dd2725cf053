"""``refine=none``: the selected boxes as the selection chose them (the paper's output)."""

from __future__ import annotations

import numpy as np

from furniseg.core.interfaces import BoxRefiner
from furniseg.core.registry import REFINE
from furniseg.core.types import Front


@REFINE.register("none")
class NoRefine(BoxRefiner):
    def __init__(self) -> None:
        pass

    def refine(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> np.ndarray:
        return boxes
