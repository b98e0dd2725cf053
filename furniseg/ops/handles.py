"""Handle cue: where the handles or knobs of a rectangle sit (paper §3.1.2, appearance).

A drawer carries its handle centred horizontally (or a symmetric pair of knobs), a door
near one vertical side, a flap near its top or bottom edge. The cue is a per-pixel
*handle mass* map, computed once per front, summarised per rectangle through integral
images (1,500 boxes cost well under a millisecond each):

* depth: handles and knobs protrude 2–4 cm from the front plane. The local front plane is a
  grey-level closing of the depth map (removes near structures narrower than the kernel;
  the rectangle's own gaps and recesses are farther, not nearer, so they stay in it), and
  the mass is the protrusion above a noise-adaptive threshold (Kinect σ grows with range),
  capped at a handle's height. Missing readings are filled from their neighbours first, so
  they neither fake a knob nor produce NaN. Handles cut into the front (finger grips, cup
  pulls, grooves: 1–3 cm wide, ~1 cm deep) are the same kind of cue and many ranges use
  only them, so with ``recess`` the residual of a grey-level *opening* (far structures
  narrower than the kernel) counts too, with its own noise threshold; gaps between
  elements are as narrow but long, and are dropped as lines.
* RGB: a compact high-contrast blob or bar: the larger of the black-hat and top-hat of
  the grey image (dark or bright handles), minus its long-line part (gaps between elements,
  wood grain), relative to the front's own contrast so gain and lighting changes cancel.

Per rectangle (inner part, a thin ring dropped so its own border lines do not count):
log mass, the mass share in the left/centre/right and top/middle/bottom thirds, left-right
balance (a knob pair is balanced, a door handle not) and the centroid's offset from the
vertical centre line, with its vertical position.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.ops.boxes import box_sums, integral

HANDLE_FEATURES = (
    "log_mass",
    "left",
    "centre",
    "right",
    "top",
    "middle",
    "bottom",
    "balance",
    "off_centre",
    "height",
)


def _kernel(k: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))


def _odd(shape: tuple[int, ...], frac: float) -> int:
    """An odd kernel size as a fraction of the map's longer side."""
    return max(3, int(round(frac * max(shape[:2]))) | 1)


def _median(x: np.ndarray) -> float:
    # every 7th value: a median of ~10^4 readings is as good and 10x cheaper
    return float(np.median(x[::7])) if x.size > 7000 else float(np.median(x))


def depth_handle_mass(
    depth: np.ndarray,
    scale: float = 0.5,
    kernel: float = 0.06,
    line: float = 0.25,
    cap_m: float = 0.06,
    min_m: float = 0.008,
    recess: bool = True,
    recess_min_m: float = 0.005,
) -> np.ndarray:
    """Protrusion (m) above the local front plane, 0 where nothing sticks out, on a map
    ``scale`` times the front's size (handles stay several pixels wide at 0.5). With
    ``recess`` also handles cut into the front (grips, finger grooves, cup pulls: a compact
    recess narrower than the kernel, at least ``recess_min_m`` deep: grips are shallower
    than knobs stand out), the larger of the two per pixel — a handle means the same thing
    to the label whether it sticks out or is cut in."""
    d = np.asarray(depth, dtype=np.float32)
    valid = (d > 0).astype(np.float32)
    size = (max(1, round(d.shape[1] * scale)), max(1, round(d.shape[0] * scale)))
    # area-averaged valid readings; a cell without any is filled from its neighbourhood
    num = cv2.resize(d * valid, size, interpolation=cv2.INTER_AREA)
    den = cv2.resize(valid, size, interpolation=cv2.INTER_AREA)
    ok = den > 0.5
    if not (den > 0).any():
        return np.zeros(size[::-1], dtype=np.float32)
    near_num = cv2.boxFilter(num, -1, (5, 5), normalize=False)
    near_den = cv2.boxFilter(den, -1, (5, 5), normalize=False)
    z_fill = _median(num[den > 0] / den[den > 0])
    small = np.where(
        den > 0.05,
        num / np.maximum(den, 0.05),
        np.where(near_den > 0.05, near_num / np.maximum(near_den, 0.05), z_fill),
    ).astype(np.float32)
    # averaging first: a closing of raw noise is biased towards the local maximum
    smooth = cv2.GaussianBlur(cv2.medianBlur(small, 5), (0, 0), 1.5)
    k = _kernel(_odd(small.shape, kernel))
    mass = _above_noise(cv2.morphologyEx(smooth, cv2.MORPH_CLOSE, k) - smooth, ok, cap_m, min_m)
    if recess:  # the opening follows the front over recesses narrower than the kernel
        cut = smooth - cv2.morphologyEx(smooth, cv2.MORPH_OPEN, k)
        mass = np.maximum(mass, _above_noise(cut, ok, cap_m, recess_min_m))
    return _without_lines(mass, _odd(small.shape, line))


def _above_noise(resid: np.ndarray, ok: np.ndarray, cap_m: float, min_m: float) -> np.ndarray:
    """The part of a plane residual (m) well above its noise, capped at a handle's size."""
    # handles cover a tiny share of the front, so the bulk of the residual is what noise
    # (and the rectification's upsampling of it) leaves after the closing: stay well above
    p = resid[ok] if ok.any() else resid.ravel()
    med = _median(p)
    thr = max(min_m, med + 4.0 * 1.4826 * _median(np.abs(p - med)))
    return np.where(ok & (resid > thr), np.minimum(resid, cap_m), 0.0).astype(np.float32)


def rgb_handle_mass(
    gray: np.ndarray, scale: float = 0.5, kernel: float = 0.05, line: float = 0.16
) -> np.ndarray:
    """Compact-blob contrast relative to the front's own contrast, ≥ 0, on a map ``scale``
    times the front's size."""
    size = (max(1, round(gray.shape[1] * scale)), max(1, round(gray.shape[0] * scale)))
    g = cv2.resize(gray.astype(np.float32), size, interpolation=cv2.INTER_AREA)
    k = _kernel(_odd(g.shape, kernel))
    hat = np.maximum(
        cv2.morphologyEx(g, cv2.MORPH_BLACKHAT, k), cv2.morphologyEx(g, cv2.MORPH_TOPHAT, k)
    )
    blob = _without_lines(hat, _odd(g.shape, line))
    # the front's typical hat response is texture and noise: only well above it counts
    ref = float(np.percentile(hat[::3, ::3], 90)) + 2.0
    return np.clip(blob / ref - 2.0, 0.0, 8.0).astype(np.float32)


def _without_lines(img: np.ndarray, n: int) -> np.ndarray:
    """Drop structures longer than ``n`` px along a row or column: gaps between elements,
    the front's outline and wood grain run the length of a part, handles do not."""
    lines = np.maximum(
        cv2.morphologyEx(img, cv2.MORPH_OPEN, np.ones((1, n), np.uint8)),
        cv2.morphologyEx(img, cv2.MORPH_OPEN, np.ones((n, 1), np.uint8)),
    )
    return img - lines


def handle_features(
    mass: np.ndarray,
    boxes: np.ndarray,
    ring: float = 0.04,
    ring_px: float = 3.0,
) -> np.ndarray:
    """(N, 10) handle layout of each box from a handle mass map (``HANDLE_FEATURES``).

    Without any mass, the shares are uniform and the offsets neutral, so a handle-less
    front reads as "no evidence" rather than as a particular layout."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(boxes)
    if n == 0:
        return np.zeros((0, len(HANDLE_FEATURES)))
    h, w = mass.shape
    m64 = mass.astype(np.float64)
    ii = integral(m64)
    ix = integral(m64 * np.arange(w)[None, :])
    iy = integral(m64 * np.arange(h)[:, None])
    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    mx, my = ring * bw + ring_px, ring * bh + ring_px
    x0 = np.clip(np.round(boxes[:, 0] + mx), 0, w - 1).astype(int)
    x1 = np.maximum(np.clip(np.round(boxes[:, 2] - mx), 1, w).astype(int), x0 + 1)
    y0 = np.clip(np.round(boxes[:, 1] + my), 0, h - 1).astype(int)
    y1 = np.maximum(np.clip(np.round(boxes[:, 3] - my), 1, h).astype(int), y0 + 1)
    total = box_sums(ii, y0, y1, x0, x1)
    area = (x1 - x0) * (y1 - y0)
    has = total > 1e-9
    safe = np.where(has, total, 1.0)
    xa, xb = x0 + (x1 - x0) // 3, x0 + 2 * (x1 - x0) // 3
    ya, yb = y0 + (y1 - y0) // 3, y0 + 2 * (y1 - y0) // 3
    left, right = box_sums(ii, y0, y1, x0, xa) / safe, box_sums(ii, y0, y1, xb, x1) / safe
    top, bottom = box_sums(ii, y0, ya, x0, x1) / safe, box_sums(ii, yb, y1, x0, x1) / safe
    cx = (box_sums(ix, y0, y1, x0, x1) / safe - x0) / np.maximum(x1 - x0, 1)
    cy = (box_sums(iy, y0, y1, x0, x1) / safe - y0) / np.maximum(y1 - y0, 1)
    balance = np.minimum(left, right) / np.maximum(np.maximum(left, right), 1e-9)
    third = 1.0 / 3.0
    # centred on "no evidence" and zero without mass, so a handle-less rectangle moves no
    # linear score; the sign says which layout the mass favours
    feats = np.stack(
        [
            np.log1p(1e3 * total / np.maximum(area, 1)),
            left - third,
            1 - left - right - third,
            right - third,
            top - third,
            1 - top - bottom - third,
            bottom - third,
            balance - 0.5,
            np.abs(cx - 0.5) - 0.25,
            cy - 0.5,
        ],
        axis=1,
    )
    feats[~has] = 0.0
    return np.nan_to_num(feats, nan=0.0, posinf=0.0, neginf=0.0)


def _features_at(mass: np.ndarray, front_hw: tuple[int, int], boxes: np.ndarray) -> np.ndarray:
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    sx, sy = mass.shape[1] / front_hw[1], mass.shape[0] / front_hw[0]
    small = boxes * np.array([sx, sy, sx, sy])
    return handle_features(mass, small, ring_px=3.0 * sx)


def rgb_handle_cues(gray: np.ndarray, boxes: np.ndarray, scale: float = 0.5) -> np.ndarray:
    """(N, 10) handle layout from the grey image (an appearance cue, p(I | r, l))."""
    return _features_at(rgb_handle_mass(gray, scale), gray.shape[:2], boxes)


def depth_handle_cues(
    depth: np.ndarray,
    boxes: np.ndarray,
    scale: float = 0.5,
    recess: bool = True,
) -> np.ndarray:
    """(N, 10) handle layout from protrusions (with ``recess`` also cut-in grips) in the
    depth map (a depth cue of the shape prior, like the paper's other depth features)."""
    mass = depth_handle_mass(depth, scale, recess=recess)
    return _features_at(mass, depth.shape[:2], boxes)
