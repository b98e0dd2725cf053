"""A third-party edge detector: thresholded grey level (registered on import)."""

import numpy as np

from furniseg.core.interfaces import EdgeDetector
from furniseg.core.registry import EDGES
from furniseg.core.types import EdgeMap


@EDGES.register("toy_edges")
class ToyEdges(EdgeDetector):
    def __init__(self, level: float = 0.5) -> None:
        self.level = level

    def detect(self, front):
        g = front.gray.astype(np.float32) / 255.0
        return EdgeMap(strength=g, binary=g > self.level)
