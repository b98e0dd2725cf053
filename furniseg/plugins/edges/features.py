"""Per-pixel features of the edge forest, computed for the whole front with a few filters.

The release feeds a 17x17 patch over 4 channels (1,156 values) per pixel; that is far too
slow in scikit-learn. These ~35 (RGB) and ~24 (depth) features summarise the same patch:
gradients at three scales, sampled offsets across the pixel (steps and thin grooves),
*line support* (mean gradient along a long horizontal/vertical window: an IE border is a
long straight line, wood grain and handles are not) and local contrast. Gradients are
divided by the image's own 99th percentile so low-contrast photos look like high-contrast
ones to the forest; depth works in millimetres relative to the fitted front plane, so a
front seen at an angle has no gradient of its own.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.ops.depth import front_plane_residual
from furniseg.ops.images import percentile

_SCALES = (1.0, 2.0, 4.0)
_LINE_WINDOWS = (15, 41)


def _blur(x: np.ndarray, sigma: float) -> np.ndarray:
    return cv2.GaussianBlur(x, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)


def _grad(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    gx = cv2.Sobel(x, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REFLECT) / 8.0
    gy = cv2.Sobel(x, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REFLECT) / 8.0
    return gx, gy


def _shift(x: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """x sampled at (row + dy, col + dx), edges replicated."""
    h, w = x.shape
    r = np.clip(np.arange(h) + dy, 0, h - 1)
    c = np.clip(np.arange(w) + dx, 0, w - 1)
    return x[r][:, c]


def _box(x: np.ndarray, kw: int, kh: int) -> np.ndarray:
    return cv2.blur(x, (kw, kh), borderType=cv2.BORDER_REFLECT)


def _offset_steps(x: np.ndarray, ks: tuple[int, ...]) -> list[np.ndarray]:
    """|x(p + k) - x(p - k)| across and x(p) - mean(x(p +- k)) (groove) in both axes."""
    out = []
    for k in ks:
        for dx, dy in ((k, 0), (0, k)):
            a, b = _shift(x, dx, dy), _shift(x, -dx, -dy)
            out.append(np.abs(a - b))
            out.append(x - 0.5 * (a + b))
    return out


def _line_support(gx: np.ndarray, gy: np.ndarray) -> list[np.ndarray]:
    ax, ay = np.abs(gx), np.abs(gy)
    iso = _box(ax + ay, 15, 15) + 1e-3
    out = []
    for n in _LINE_WINDOWS:
        hor = _box(ay, n, 1)  # a horizontal border: |d/dy| high along a row
        ver = _box(ax, 1, n)
        out += [hor, ver, hor / iso, ver / iso]
    return out


def gather(maps: list[np.ndarray], idx: np.ndarray) -> np.ndarray:
    """Features of the pixels ``idx`` (flat indices) -> (n, F) float32. Stacking only the
    pixels that are needed is ~10x cheaper than stacking whole maps."""
    out = np.empty((len(maps), len(idx)), np.float32)
    for i, m in enumerate(maps):
        np.take(m.reshape(-1), idx, out=out[i])
    # trees walk one sample at a time: row-major samples are ~2x faster to predict
    return np.ascontiguousarray(out.T)


def rgb_features(rgb: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """F float32 feature maps (h, w) and the candidate score (normalised gradient, σ=1)."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32) / 255.0
    g = lab[..., 0]
    gx1, gy1 = _grad(_blur(g, 1.0))
    mag1 = np.sqrt(gx1 * gx1 + gy1 * gy1)
    norm = max(percentile(mag1, 99), 1e-3)
    g = g / norm  # contrast normalisation: every gradient below is in units of the 99th pct
    feats: list[np.ndarray] = []
    gxs, gys = [], []
    for s in _SCALES:
        gx, gy = _grad(_blur(g, s))
        ax, ay = np.abs(gx), np.abs(gy)
        feats += [ax, ay, np.sqrt(ax * ax + ay * ay), (ax - ay) / (ax + ay + 1e-3)]
        gxs.append(gx)
        gys.append(gy)
    feats += _line_support(gxs[0], gys[0])
    g2 = _blur(g, 1.0)
    feats += _offset_steps(g2, (2, 5))
    for ch in (lab[..., 1], lab[..., 2]):
        c = _blur(ch, 1.0) / norm
        feats += [
            np.abs(_shift(c, 3, 0) - _shift(c, -3, 0)),
            np.abs(_shift(c, 0, 3) - _shift(c, 0, -3)),
        ]
    for n in (7, 21):
        m = _box(g, n, n)
        feats.append(np.sqrt(np.maximum(_box(g * g, n, n) - m * m, 0)))
    mag = feats[2]
    # non-maximum along the dominant direction: sharp borders peak, blurry texture does not
    horiz = gys[0] ** 2 >= gxs[0] ** 2
    nb = np.where(
        horiz,
        np.maximum(_shift(mag, 0, 1), _shift(mag, 0, -1)),
        np.maximum(_shift(mag, 1, 0), _shift(mag, -1, 0)),
    )
    feats.append(mag / (nb + 1e-3))
    return [f.astype(np.float32, copy=False) for f in feats], mag1 / norm


def depth_features(depth: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """F float32 depth feature maps (mm, clipped) and the candidate score."""
    r, missing = front_plane_residual(depth)
    r = np.clip(r, -500.0, 500.0)
    feats: list[np.ndarray] = []
    gxs, gys = [], []
    for s in (1.0, 2.0):
        gx, gy = _grad(_blur(r, s))
        ax, ay = np.minimum(np.abs(gx), 100), np.minimum(np.abs(gy), 100)
        feats += [ax, ay, np.sqrt(ax * ax + ay * ay)]
        gxs.append(gx)
        gys.append(gy)
    feats += _line_support(np.clip(gxs[0], -100, 100), np.clip(gys[0], -100, 100))
    feats += [np.clip(f, -200, 200) for f in _offset_steps(_blur(r, 1.0), (2, 5))]
    feats.append(np.clip(r - _box(r, 21, 21), -200, 200))  # recess relative to surroundings
    m = missing.astype(np.float32)
    feats += [_box(m, 5, 5), _box(m, 11, 11)]
    return [f.astype(np.float32, copy=False) for f in feats], feats[2]
