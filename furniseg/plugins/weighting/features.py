"""Shape-prior features of rectangles (paper §3.1.2, "shape prior" and "inclusion of depth").

RGB features: relative width, relative height, log aspect ratio and the diagonal angle
ratio. Depth features (only when depth is on): the rectangle's depth relative to the
front plane, that depth in relation to width and height, the depth variation inside the
rectangle and the share of recessed readings. Every depth statistic is computed from
valid readings only (0 = no reading) through integral images, so 1,500 boxes cost a few
milliseconds, and a rectangle without readings gets the front plane's values — never NaN.
"""

from __future__ import annotations

import numpy as np

from furniseg.ops.boxes import box_sums, integral

RGB_FEATURES = ("rel_w", "rel_h", "log_aspect", "diag_angle")
DEPTH_FEATURES = ("rel_depth", "depth_ratio", "depth_per_w", "depth_per_h", "depth_std", "recessed")

# Depth differences are clipped to this window (metres) before averaging, so that a few
# wild readings (flying pixels at depth edges, the wall seen through a gap) cannot dominate.
_CLIP = (-0.3, 1.0)


def rgb_shape_features(boxes: np.ndarray, front_size: tuple[int, int]) -> np.ndarray:
    """(N, 4) features from box geometry alone, relative to the front (h, w)."""
    h_f, w_f = float(front_size[0]), float(front_size[1])
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    w = np.maximum(boxes[:, 2] - boxes[:, 0], 1.0)
    h = np.maximum(boxes[:, 3] - boxes[:, 1], 1.0)
    return np.stack([w / w_f, h / h_f, np.log(w / h), np.arctan2(h, w) / (np.pi / 2)], axis=1)


def front_plane_depth(depth: np.ndarray, band: float = 0.06) -> float:
    """Robust depth (m) of the front plane, from valid readings only.

    The nearer of two medians: over a border band of the front (the carcass, which stays
    on the front plane even in a bookcase full of recesses) and over the whole front (which
    wins when the front's outline has no carcass and its border runs through recesses).
    Returns 0.0 when the front has no valid reading at all."""
    h, w = depth.shape
    bh, bw = max(1, int(round(band * h))), max(1, int(round(band * w)))
    mask = np.zeros((h, w), dtype=bool)
    mask[:bh], mask[-bh:], mask[:, :bw], mask[:, -bw:] = True, True, True, True
    valid = depth > 0
    if not valid.any():
        return 0.0
    whole = float(np.median(depth[valid]))
    border = depth[mask & valid]
    return min(whole, float(np.median(border))) if border.size >= 20 else whole


def depth_shape_features(
    boxes: np.ndarray,
    depth: np.ndarray,
    inner: float = 0.15,
    recess_m: float = 0.03,
) -> np.ndarray:
    """(N, 6) depth features over the inner part of each box (``inner`` of each side
    trimmed, so the rectangle's own depth edges and gaps do not leak in)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = boxes.shape[0]
    h, w = depth.shape
    z0 = front_plane_depth(depth)
    valid = depth > 0
    if n == 0 or z0 <= 0:
        return np.zeros((n, len(DEPTH_FEATURES)))
    diff = np.where(valid, np.clip(depth - z0, *_CLIP), 0.0)
    ii_n = integral(valid.astype(np.float64))
    ii_s = integral(diff)
    ii_q = integral(diff * diff)
    ii_r = integral((valid & (depth - z0 > recess_m)).astype(np.float64))

    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    cnt = _inner_sums(ii_n, boxes, inner)[0]
    safe = np.maximum(cnt, 1.0)
    mean = _inner_sums(ii_s, boxes, inner)[0] / safe
    var = np.maximum(_inner_sums(ii_q, boxes, inner)[0] / safe - mean**2, 0.0)
    rec = _inner_sums(ii_r, boxes, inner)[0] / safe
    has = cnt >= 3  # too few readings: treat as lying on the front plane
    mean, var, rec = np.where(has, mean, 0.0), np.where(has, var, 0.0), np.where(has, rec, 0.0)

    rel_w = np.maximum(bw / w, 0.05)
    rel_h = np.maximum(bh / h, 0.05)
    return np.stack([mean, mean / z0, mean / rel_w, mean / rel_h, np.sqrt(var), rec], axis=1)


def shape_features(
    boxes: np.ndarray,
    front_size: tuple[int, int],
    depth: np.ndarray | None,
    handles: bool = False,
    gray: np.ndarray | None = None,
    grips: bool = False,
) -> np.ndarray:
    """Shape-prior features: RGB ones, plus depth ones when ``depth`` is given (with
    ``handles`` also where protruding handles sit, ``handles.depth_handle_cues``, with
    ``grips`` also cut-in ones), plus
    the layout context read from ``gray`` when it is given (``context``)."""
    feats = rgb_shape_features(boxes, front_size)
    if gray is not None:
        from furniseg.plugins.weighting.context import context_features

        feats = np.concatenate([feats, context_features(gray, boxes)], axis=1)
    if depth is not None:
        parts = [feats, depth_shape_features(boxes, depth)]
        if handles:
            from furniseg.ops.handles import depth_handle_cues

            parts.append(depth_handle_cues(depth, boxes, recess=grips))
        feats = np.concatenate(parts, axis=1)
    return np.nan_to_num(feats, nan=0.0, posinf=0.0, neginf=0.0)


APPEARANCE_CUES = ("brightness", "contrast", "texture", "saturation", "orientation")


def _inner_sums(ii: np.ndarray, boxes: np.ndarray, inner: float) -> tuple[np.ndarray, np.ndarray]:
    """Sums of an integral image over the inner part of each box, and the pixel counts."""
    h, w = ii.shape[0] - 1, ii.shape[1] - 1
    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    c0 = np.clip(np.floor(boxes[:, 0] + inner * bw), 0, w - 1).astype(int)
    c1 = np.maximum(np.clip(np.ceil(boxes[:, 2] - inner * bw), 1, w).astype(int), c0 + 1)
    r0 = np.clip(np.floor(boxes[:, 1] + inner * bh), 0, h - 1).astype(int)
    r1 = np.maximum(np.clip(np.ceil(boxes[:, 3] - inner * bh), 1, h).astype(int), r0 + 1)
    return box_sums(ii, r0, r1, c0, c1), ((r1 - r0) * (c1 - c0)).astype(np.float64)


def appearance_cues(front, boxes: np.ndarray, inner: float = 0.1) -> np.ndarray:
    """(N, 5) cheap region statistics of each box relative to the whole front: log
    brightness ratio, log contrast ratio, log gradient-energy ratio, saturation difference
    and log ratio of horizontal to vertical gradient energy. Ratios to the front's own
    statistics keep them stable under global gain and lighting changes."""
    import cv2

    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(boxes) == 0:
        return np.zeros((0, len(APPEARANCE_CUES)))
    gray = front.gray.astype(np.float64) + 1.0
    g32 = gray.astype(np.float32)
    gx = np.abs(cv2.Sobel(g32, cv2.CV_32F, 1, 0, ksize=3)).astype(np.float64)
    gy = np.abs(cv2.Sobel(g32, cv2.CV_32F, 0, 1, ksize=3)).astype(np.float64)
    hsv = cv2.cvtColor(front.rgb, cv2.COLOR_RGB2HSV)
    sat = hsv[:, :, 1].astype(np.float64) / 255.0
    stats = {}
    for key, img in (("g", gray), ("q", gray * gray), ("x", gx), ("y", gy), ("s", sat)):
        s, cnt = _inner_sums(integral(img), boxes, inner)
        stats[key] = s / cnt
    var = np.maximum(stats["q"] - stats["g"] ** 2, 0.0)
    f_mean, f_std = float(gray.mean()), float(gray.std()) + 1.0
    f_grad = float(gx.mean() + gy.mean()) + 1e-3
    eps = 1e-3
    feats = np.stack(
        [
            np.log(stats["g"] / f_mean),
            np.log((np.sqrt(var) + 1.0) / f_std),
            np.log((stats["x"] + stats["y"] + eps) / f_grad),
            stats["s"] - float(sat.mean()),
            np.log((stats["x"] + eps) / (stats["y"] + eps)),
        ],
        axis=1,
    )
    return np.nan_to_num(feats, nan=0.0, posinf=0.0, neginf=0.0)
