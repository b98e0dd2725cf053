"""Hand-drawn furniture fronts for tests, pictures and robustness checks of the proposal
stage (not a dataset: the built-in generator is ``data=synthetic``).

``toy_front`` draws a front of IEs (doors, drawers, shelves) separated by dark gaps, with
handles, optional wood-grain texture, noise, blur and reduced contrast, plus a matching
depth map (shelves recessed, gaps slightly deeper, some readings missing).
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.types import Front


def grid_layout(
    w: int, h: int, columns: list[list[float]], col_widths: list[float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes of a front split into columns, each column split into rows of the given
    relative heights. Label: tall cells doors, short cells drawers, every 4th cell a shelf."""
    cw = np.asarray(col_widths if col_widths is not None else [1.0] * len(columns), float)
    xs = np.concatenate([[0.0], np.cumsum(cw / cw.sum() * w)])
    boxes, labels = [], []
    k = 0
    for c, rows in enumerate(columns):
        rh = np.asarray(rows, float)
        ys = np.concatenate([[0.0], np.cumsum(rh / rh.sum() * h)])
        for r in range(len(rows)):
            x0, x1, y0, y1 = round(xs[c]), round(xs[c + 1]), round(ys[r]), round(ys[r + 1])
            boxes.append([x0, y0, x1, y1])
            labels.append(2 if k % 4 == 3 else (0 if (y1 - y0) > 0.4 * h else 1))
            k += 1
    return np.array(boxes, float), np.array(labels, np.int64)


def toy_front(
    boxes: np.ndarray,
    labels: np.ndarray,
    w: int,
    h: int,
    seed: int = 0,
    noise: float = 4.0,
    blur: float = 0.0,
    contrast: float = 1.0,
    texture: float = 0.0,
    gap: int = 2,
    with_depth: bool = True,
) -> Front:
    rng = np.random.default_rng(seed)
    base = rng.uniform(120, 200, size=3)
    img = np.empty((h, w, 3), np.float32)
    img[:] = base
    depth = np.full((h, w), 1.5, np.float32)
    for (x0, y0, x1, y1), lab in zip(boxes.astype(int), labels, strict=True):
        if lab == 2:  # open compartment: carcass boards around a dark, recessed inside
            t = max(3, gap + 1)
            img[y0:y1, x0:x1] = base * 0.8
            img[y0 + t : y1 - t, x0 + t : x1 - t] = base * rng.uniform(0.25, 0.45)
            depth[y0 + t : y1 - t, x0 + t : x1 - t] = 1.5 + rng.uniform(0.25, 0.4)
        else:
            img[y0:y1, x0:x1] = base * rng.uniform(0.9, 1.1, size=3)
            depth[y0:y1, x0:x1] = 1.5 - 0.005
            cx, cy = (x0 + x1) // 2, y0 + max(6, (y1 - y0) // 5) if lab == 1 else (y0 + y1) // 2
            if lab == 0:
                cx = x1 - max(8, (x1 - x0) // 8)
            hw, hh = (max(4, (x1 - x0) // 8), 2) if lab == 1 else (2, max(4, (y1 - y0) // 10))
            cv2.rectangle(img, (cx - hw, cy - hh), (cx + hw, cy + hh), (40, 40, 40), -1)
            depth[cy - hh : cy + hh + 1, cx - hw : cx + hw + 1] = 1.5 - 0.03
    # gaps between elements: thin dark, slightly deeper grooves on every IE border
    for x0, y0, x1, y1 in boxes.astype(int):
        for img_val, dep_val in ((base * 0.3, 1.5 + 0.01),):
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), img_val.tolist(), gap // 2 or 1)
            m = np.zeros((h, w), np.uint8)
            cv2.rectangle(m, (x0, y0), (x1 - 1, y1 - 1), 1, gap // 2 or 1)
            depth[m > 0] = np.maximum(depth[m > 0], dep_val)
    if texture > 0:
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        grain = np.sin(xx * 0.35 + 3 * np.sin(yy * 0.05)) + 0.5 * rng.standard_normal((h, w))
        img += texture * cv2.GaussianBlur(grain.astype(np.float32), (0, 0), 1.0)[..., None]
    img = (img - img.mean()) * contrast + img.mean()
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img += rng.normal(0, noise, size=img.shape)
    rgb = np.clip(img, 0, 255).astype(np.uint8)
    dep = None
    if with_depth:
        dep = depth + rng.normal(0, 0.002, size=depth.shape).astype(np.float32)
        dep[rng.random((h, w)) < 0.02] = 0.0  # lost readings
    return Front(sample_id=seed, rgb=rgb, depth=dep, H=np.eye(3), gt_boxes=boxes, gt_labels=labels)
