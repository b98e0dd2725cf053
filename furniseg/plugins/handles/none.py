"""``handles=none``: no handle stage; elements carry no handles."""

from __future__ import annotations

import numpy as np

from furniseg.core.interfaces import HandleDetector
from furniseg.core.registry import HANDLES
from furniseg.core.types import Front


@HANDLES.register("none")
class NoHandles(HandleDetector):
    def __init__(self) -> None:
        pass

    def detect(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> list[np.ndarray]:
        return [np.zeros((0, 4)) for _ in range(len(boxes))]
