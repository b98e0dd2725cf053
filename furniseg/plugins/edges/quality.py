"""Edge-map quality against the true IE borders (the ``edges/f1`` metric)."""

from __future__ import annotations

import cv2
import numpy as np


def border_mask(gt_boxes: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Pixels on the outline of each true box (front frame). A box ``[x0, y0, x1, y1]``
    (x1 exclusive) has its outline on columns x0 and x1 - 1 and rows y0 and y1 - 1."""
    h, w = shape
    mask = np.zeros((h, w), dtype=np.uint8)
    for x0, y0, x1, y1 in np.asarray(gt_boxes, dtype=np.float64).reshape(-1, 4):
        a = int(np.clip(round(x0), 0, w - 1))
        b = int(np.clip(round(y0), 0, h - 1))
        c = int(np.clip(round(x1) - 1, 0, w - 1))
        d = int(np.clip(round(y1) - 1, 0, h - 1))
        cv2.rectangle(mask, (a, b), (c, d), 1, thickness=1)
    return mask.astype(bool)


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
