"""Pictures of the proposal stage: the edge map(s) and the pool drawn over the front."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from furniseg.core.types import EdgeMap, Front, ProposalPool

# BGR-free: everything here is RGB; origin -> colour
_COLOURS = {
    "front": (255, 255, 255),
    "lines": (0, 200, 255),
    "split": (255, 80, 80),
    "merge": (80, 255, 80),
}


def proposal_picture(front: Front, edges: EdgeMap, pool: ProposalPool) -> np.ndarray:
    """Side by side (RGB uint8): the front, the edge layers (forest/RGB red, depth green,
    Canny blue, binary map white), the pool coloured by origin over a dimmed front, and
    the ground truth in the last panel (yellow)."""
    h, w = front.height, front.width
    edge = np.zeros((h, w, 3), np.uint8)
    for name, ch in (("rgb", 0), ("depth", 1), ("canny", 2)):
        layer = edges.layers.get(name)
        if layer is not None:
            edge[..., ch] = np.clip(np.asarray(layer, np.float32) * 255, 0, 255).astype(np.uint8)
    binary = edges.binary & ~edge.any(axis=2)
    edge[binary] = 255
    over = (front.rgb.astype(np.float32) * 0.45).astype(np.uint8)
    # draw small boxes last so the large ones do not hide them
    area = (pool.boxes[:, 2] - pool.boxes[:, 0]) * (pool.boxes[:, 3] - pool.boxes[:, 1])
    for k in np.argsort(-area):
        x0, y0, x1, y1 = pool.boxes[k]
        col = _COLOURS.get(
            str(pool.origin[k]) if k < len(pool.origin) else "lines", (200, 200, 200)
        )
        cv2.rectangle(over, (int(x0), int(y0)), (int(x1) - 1, int(y1) - 1), col, 1)
    gt = front.rgb.copy()
    for x0, y0, x1, y1 in front.gt_boxes:
        cv2.rectangle(gt, (int(x0), int(y0)), (int(x1) - 1, int(y1) - 1), (255, 230, 0), 2)
    sep = np.full((h, 4, 3), 255, np.uint8)
    return np.concatenate([front.rgb, sep, edge, sep, over, sep, gt], axis=1)


def save_proposal_picture(
    front: Front, edges: EdgeMap, pool: ProposalPool, path: str | Path
) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(proposal_picture(front, edges, pool), cv2.COLOR_RGB2BGR))
    return path
