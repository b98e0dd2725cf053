"""Hand-drawn furniture fronts for the weighting tests (independent of the data generator).

Doors are tall with a vertical bar handle near the opening edge, drawers wide and short
with a centred horizontal handle, shelves are recessed (deeper in the depth map) with a
darker interior and a shelf board. Sizes vary so that the classes overlap a little.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.types import Front


def draw_element(rgb: np.ndarray, depth: np.ndarray, box, label: int, rng) -> None:
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    w, h = x1 - x0, y1 - y0
    base = int(rng.integers(150, 220))
    rgb[y0:y1, x0:x1] = base
    cv2.rectangle(rgb, (x0, y0), (x1 - 1, y1 - 1), (40, 40, 40), 2)
    dark = (30, 30, 30)
    if label == 0:  # door: vertical bar handle near the left or right edge
        hx = x0 + int(0.1 * w) if rng.random() < 0.5 else x1 - int(0.1 * w)
        cy = y0 + h // 2
        cv2.line(rgb, (hx, cy - h // 8), (hx, cy + h // 8), dark, 3)
    elif label == 1:  # drawer: centred horizontal handle
        cx, cy = x0 + w // 2, y0 + int(h * rng.uniform(0.3, 0.5))
        cv2.line(rgb, (cx - w // 8, cy), (cx + w // 8, cy), dark, 3)
    else:  # shelf: dark recessed interior, side-wall shading, a board
        rgb[y0:y1, x0:x1] = base // 3
        cv2.rectangle(rgb, (x0 + 4, y0 + 4), (x1 - 5, y1 - 5), (base // 2,) * 3, 2)
        by = y0 + int(h * rng.uniform(0.4, 0.6))
        cv2.line(rgb, (x0, by), (x1 - 1, by), (base // 2,) * 3, 3)
        depth[y0:y1, x0:x1] += 0.35


def random_front(rng, size=(350, 500), noise: float = 4.0, holes: float = 0.05) -> Front:
    """A front split into columns, each a door, a drawer stack or a shelf stack."""
    h, w = size
    rgb = np.full((h, w, 3), 120, dtype=np.uint8)
    depth = np.full((h, w), 1.5, dtype=np.float32)
    boxes, labels = [], []
    m = 10.0  # carcass frame around the elements, on the front plane
    h_in = h - 2 * m
    x = m
    while x < w - m - 40:
        cw = min(float(rng.uniform(90, 200)), w - m - x)
        kind = int(rng.integers(0, 3))
        if kind == 0:
            items = [(x, m, x + cw, m + h_in, 0)]
        else:
            k = int(rng.integers(2, 5))
            ys = np.linspace(m, m + h_in, k + 1)
            items = [(x, ys[i], x + cw, ys[i + 1], kind) for i in range(k)]
        for x0, y0, x1, y1, lab in items:
            draw_element(rgb, depth, (x0, y0, x1, y1), lab, rng)
            boxes.append([x0, y0, x1, y1])
            labels.append(lab)
        x += cw
    img = rgb.astype(np.float64) + rng.normal(0, noise, rgb.shape)
    rgb = np.clip(img, 0, 255).astype(np.uint8)
    depth = depth + rng.normal(0, 0.004, depth.shape).astype(np.float32)
    depth[rng.random(depth.shape) < holes] = 0.0
    return Front(
        sample_id=int(rng.integers(1 << 30)),
        rgb=rgb,
        depth=depth.astype(np.float32),
        H=np.eye(3),
        gt_boxes=np.asarray(boxes, dtype=np.float64),
        gt_labels=np.asarray(labels, dtype=np.int64),
    )


def random_fronts(n: int, seed: int = 0, **kw) -> list[Front]:
    rng = np.random.default_rng(seed)
    return [random_front(rng, **kw) for _ in range(n)]


def without_depth(front: Front) -> Front:
    return Front(
        sample_id=front.sample_id,
        rgb=front.rgb,
        depth=None,
        H=front.H,
        gt_boxes=front.gt_boxes,
        gt_labels=front.gt_labels,
    )


class NoDepthFront(Front):
    """A front whose depth attribute explodes when read: proves depth off never reads it."""

    @property
    def depth(self):  # type: ignore[override]
        raise AssertionError("depth was read with use_depth=False")

    @depth.setter
    def depth(self, value) -> None:
        pass


def no_depth(f: Front) -> Front:
    return NoDepthFront(
        sample_id=f.sample_id,
        rgb=f.rgb,
        depth=None,
        H=f.H,
        gt_boxes=f.gt_boxes,
        gt_labels=f.gt_labels,
    )


def class_accuracy(model, fronts) -> np.ndarray:
    hits, total = np.zeros(3), np.zeros(3)
    for f in fronts:
        pool = model.weigh(f, f.gt_boxes)
        np.add.at(hits, f.gt_labels, pool.probs.argmax(1) == f.gt_labels)
        np.add.at(total, f.gt_labels, 1)
    return hits / np.maximum(total, 1)
