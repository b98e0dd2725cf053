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


def _integral(img: np.ndarray) -> np.ndarray:
    ii = np.zeros((img.shape[0] + 1, img.shape[1] + 1), dtype=np.float64)
    np.cumsum(np.cumsum(img, axis=0, dtype=np.float64), axis=1, out=ii[1:, 1:])
    return ii


def _box_sums(ii: np.ndarray, r0: np.ndarray, r1: np.ndarray, c0: np.ndarray, c1: np.ndarray):
    return ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]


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
    ii_n = _integral(valid.astype(np.float64))
    ii_s = _integral(diff)
    ii_q = _integral(diff * diff)
    ii_r = _integral((valid & (depth - z0 > recess_m)).astype(np.float64))

    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    c0 = np.clip(np.floor(boxes[:, 0] + inner * bw), 0, w - 1).astype(int)
    c1 = np.clip(np.ceil(boxes[:, 2] - inner * bw), 1, w).astype(int)
    r0 = np.clip(np.floor(boxes[:, 1] + inner * bh), 0, h - 1).astype(int)
    r1 = np.clip(np.ceil(boxes[:, 3] - inner * bh), 1, h).astype(int)
    c1, r1 = np.maximum(c1, c0 + 1), np.maximum(r1, r0 + 1)

    cnt = _box_sums(ii_n, r0, r1, c0, c1)
    safe = np.maximum(cnt, 1.0)
    mean = _box_sums(ii_s, r0, r1, c0, c1) / safe
    var = np.maximum(_box_sums(ii_q, r0, r1, c0, c1) / safe - mean**2, 0.0)
    rec = _box_sums(ii_r, r0, r1, c0, c1) / safe
    has = cnt >= 3  # too few readings: treat as lying on the front plane
    mean, var, rec = np.where(has, mean, 0.0), np.where(has, var, 0.0), np.where(has, rec, 0.0)

    rel_w = np.maximum(bw / w, 0.05)
    rel_h = np.maximum(bh / h, 0.05)
    return np.stack([mean, mean / z0, mean / rel_w, mean / rel_h, np.sqrt(var), rec], axis=1)


def shape_features(
    boxes: np.ndarray, front_size: tuple[int, int], depth: np.ndarray | None
) -> np.ndarray:
    """Shape-prior features: RGB ones, plus depth ones when ``depth`` is given."""
    feats = rgb_shape_features(boxes, front_size)
    if depth is not None:
        feats = np.concatenate([feats, depth_shape_features(boxes, depth)], axis=1)
    return np.nan_to_num(feats, nan=0.0, posinf=0.0, neginf=0.0)
