"""``articulation=none``: no hinge sides; doors are written without one."""

from __future__ import annotations

import numpy as np

from furniseg.core.interfaces import Articulation
from furniseg.core.registry import ARTICULATION
from furniseg.core.types import Front


@ARTICULATION.register("none")
class NoArticulation(Articulation):
    def __init__(self) -> None:
        pass

    def infer(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray, handles: list[np.ndarray]
    ) -> list[str]:
        return ["" for _ in range(len(boxes))]
