"""``edges=canny``: the unsupervised baseline edge map (multi-scale Canny, paper §3.1.1)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from furniseg.core.interfaces import EdgeDetector
from furniseg.core.registry import EDGES
from furniseg.core.types import EdgeMap, Front
from furniseg.ops.images import ridge_mask
from furniseg.plugins.edges.common import add_border, canny_multiscale, depth_to_gray


@EDGES.register("canny")
class CannyEdges(EdgeDetector):
    """Canny on the grey front at several scales; with depth on, also on the depth map,
    OR-fused. ``strength`` is the binary map as 0/1 (Canny has no calibrated score)."""

    def __init__(
        self,
        scales: tuple[float, ...] = (0.75, 1.3),
        sigma: float = 1.0,
        high_max: float = 200.0,
        low_ratio: float = 0.5,
        threshold: Literal["otsu_gradient", "otsu_gray"] = "otsu_gradient",
        border: int = 1,
        ridge_sigma: float = 2.0,
        ridge_k: float = 5.0,
        use_depth: bool = False,
    ) -> None:
        self.scales = scales
        self.sigma = sigma
        self.high_max = high_max
        self.low_ratio = low_ratio
        self.threshold = threshold
        self.border = border
        self.ridge_sigma = ridge_sigma
        self.ridge_k = ridge_k
        self.use_depth = use_depth

    def _canny(self, gray: np.ndarray) -> np.ndarray:
        return canny_multiscale(
            gray, tuple(self.scales), self.sigma, self.high_max, self.low_ratio, self.threshold
        )

    def detect(self, front: Front) -> EdgeMap:
        rgb = self._canny(front.gray)
        layers = {"rgb": rgb, "canny": rgb}
        binary = rgb
        if self.use_depth and front.depth is not None:
            dep = self._canny(depth_to_gray(front.depth))
            layers["depth"] = dep
            layers["depth_binary"] = dep
            binary = binary | dep
        binary = add_border(binary, self.border)
        if self.ridge_k > 0:
            # kept apart from ``binary``: the line detector votes on it with its own budget
            layers["ridge"] = ridge_mask(front.gray, self.ridge_sigma, self.ridge_k)
        return EdgeMap(strength=binary.astype(np.float32), binary=binary, layers=layers)
