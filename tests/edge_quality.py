"""Edge-map quality against the true IE borders (the ``edges/f1`` metric)."""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.evaluation import border_mask


def _near(mask: np.ndarray, tol: int) -> np.ndarray:
    if tol <= 0:
        return mask
    k = np.ones((2 * tol + 1, 2 * tol + 1), np.uint8)
    return cv2.dilate(mask.astype(np.uint8), k) > 0


def edge_f1(
    binary: np.ndarray, gt_boxes: np.ndarray, shape: tuple[int, int], tol: int = 2
) -> float:
    """F-measure of a binary edge map against the true borders with a ``tol``-px tolerance
    (chessboard): precision = edge pixels within tol of a true border, recall = border
    pixels within tol of an edge pixel. The front's outline is left out: every detector
    adds it, so it would only inflate the figure."""
    h, w = shape
    gt = border_mask(gt_boxes, (h, w))
    inner = np.zeros((h, w), dtype=bool)
    m = tol + 1
    inner[m : h - m, m : w - m] = True
    edges = np.asarray(binary, dtype=bool) & inner
    gt = gt & inner
    n_e, n_g = int(edges.sum()), int(gt.sum())
    if n_g == 0 and n_e == 0:
        return 1.0
    if n_g == 0 or n_e == 0:
        return 0.0
    precision = float((edges & _near(gt, tol)).sum()) / n_e
    recall = float((gt & _near(edges, tol)).sum()) / n_g
    if precision + recall == 0:
        return 0.0
    return 2 * precision * recall / (precision + recall)
