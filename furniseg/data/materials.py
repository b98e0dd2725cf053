"""Surface finishes: procedural wood grain, painted and plain boards, metal, glass, and the
wall and floor behind the furniture. ``albedo`` is evaluated on surface coordinates in metres,
so texture scale follows perspective like a real surface's."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

_N = 256  # side of the tiling noise textures


def smooth_noise(rng: np.random.Generator, cells: int) -> np.ndarray:
    small = rng.standard_normal((cells, cells)).astype(np.float32)
    big = cv2.resize(small, (_N, _N), interpolation=cv2.INTER_CUBIC)
    return (big / (np.abs(big).max() + 1e-6)).astype(np.float32)


@dataclass
class Material:
    kind: str  # wood, paint, plain, metal, glass, dark, wall, floor_wood, floor_tile, carpet
    color: np.ndarray  # (3,) linear RGB in [0, 1]
    lo: np.ndarray  # low-frequency noise (_N, _N)
    hi: np.ndarray  # high-frequency noise (_N, _N)
    grain_freq: float = 40.0  # wood rings per metre across the grain
    grain_depth: float = 0.25
    scale: float = 1.0
    shininess: float = 0.0


def _sample(tex: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return tex[a.astype(np.int64) % _N, b.astype(np.int64) % _N]


WOODS = [
    (0.55, 0.36, 0.2),
    (0.72, 0.55, 0.36),
    (0.42, 0.26, 0.15),
    (0.82, 0.68, 0.5),
    (0.3, 0.2, 0.13),
    (0.65, 0.5, 0.38),
]
PAINTS = [
    (0.85, 0.85, 0.82),
    (0.2, 0.28, 0.4),
    (0.55, 0.6, 0.5),
    (0.7, 0.2, 0.18),
    (0.15, 0.15, 0.16),
    (0.85, 0.75, 0.55),
    (0.4, 0.5, 0.6),
    (0.6, 0.62, 0.65),
]
PLAINS = [
    (0.92, 0.92, 0.9),
    (0.85, 0.86, 0.86),
    (0.7, 0.71, 0.72),
    (0.96, 0.95, 0.93),
    (0.55, 0.56, 0.57),
]
METALS = [(0.7, 0.7, 0.72), (0.12, 0.12, 0.12), (0.7, 0.55, 0.3), (0.5, 0.5, 0.52)]


def make_material(kind: str, rng: np.random.Generator, color: tuple | None = None) -> Material:
    if color is None:
        palette = {"wood": WOODS, "paint": PAINTS, "plain": PLAINS, "metal": METALS}.get(kind)
        if palette is None:
            color = tuple(rng.uniform(0.2, 0.9, 3))
        else:
            color = palette[int(rng.integers(len(palette)))]
    jitter = rng.uniform(0.9, 1.1, 3) * rng.uniform(0.85, 1.15)
    # palettes are written as display (sRGB-like) colours; shading happens in linear light
    c = (np.clip(np.asarray(color) * jitter, 0.02, 1.0) ** 2.2).astype(np.float32)
    return Material(
        kind=kind,
        color=c,
        lo=smooth_noise(rng, int(rng.integers(4, 10))),
        hi=smooth_noise(rng, 128),
        grain_freq=float(rng.uniform(25, 90)),
        grain_depth=float(rng.uniform(0.1, 0.4)),
        scale=float(rng.uniform(0.7, 1.4)),
        shininess=float(rng.uniform(0.0, 0.25)),
    )


def albedo(m: Material, s: np.ndarray, t: np.ndarray, grain_along_t: bool = True) -> np.ndarray:
    """Surface colour at surface coordinates (s, t) in metres; returns (N, 3) float32."""
    k = m.kind
    if k == "wood":
        across, along = (s, t) if grain_along_t else (t, s)
        warp = _sample(m.lo, along * 40 * m.scale, across * 60 * m.scale)
        g = np.sin(2 * np.pi * (across * m.grain_freq + 2.5 * warp))
        rings = (0.5 + 0.5 * g) ** 3
        streak = _sample(m.hi, along * 30, across * 900)
        v = 1.0 - m.grain_depth * rings + 0.07 * streak
    elif k in ("paint", "wall"):
        v = 1.0 + 0.03 * _sample(m.lo, s * 20, t * 20) + 0.015 * _sample(m.hi, s * 700, t * 700)
    elif k == "plain":
        v = 1.0 + 0.01 * _sample(m.hi, s * 500, t * 500)
    elif k == "metal":
        v = (
            0.75
            + 0.4 * (0.5 + 0.5 * np.sin((s + t) * 60.0))
            + 0.05 * _sample(m.hi, s * 900, t * 90)
        )
    elif k == "glass":
        band = np.clip(np.sin((s * 1.3 + t) * 6.0 + 3 * m.scale), 0, 1) ** 4
        v = 0.45 + 0.6 * band + 0.05 * _sample(m.lo, s * 10, t * 10)
    elif k == "floor_wood":
        plank_w = 0.1 + 0.1 * m.scale
        plank = np.floor(s / plank_w)
        shade = 1.0 + 0.12 * _sample(m.hi, plank * 37.0, plank * 11.0)
        frac = s / plank_w - plank
        seam = np.where((frac < 0.03) | (frac > 0.97), 0.6, 1.0)
        g = np.sin(2 * np.pi * (s * m.grain_freq + 3 * _sample(m.lo, t * 20, s * 80)))
        v = shade * seam * (1.0 - 0.5 * m.grain_depth * (0.5 + 0.5 * g) ** 3)
    elif k == "floor_tile":
        size = 0.2 + 0.3 * m.scale
        fs, ft = (s / size) % 1.0, (t / size) % 1.0
        grout = (fs < 0.02) | (ft < 0.02)
        v = np.where(grout, 0.6, 1.0 + 0.05 * _sample(m.lo, s * 30, t * 30))
    elif k == "carpet":
        v = 1.0 + 0.12 * _sample(m.hi, s * 2000, t * 2000) + 0.05 * _sample(m.lo, s * 10, t * 10)
    else:  # dark cavities behind fronts and gaps
        v = 1.0 + 0.05 * _sample(m.hi, s * 300, t * 300)
    return (v[:, None] * m.color[None, :]).astype(np.float32)


def finish_material(rng: np.random.Generator) -> Material:
    """The fronts' finish: wood grain, paint or plain white/grey (weak edges are common)."""
    kind = str(rng.choice(["wood", "paint", "plain"], p=[0.4, 0.3, 0.3]))
    return make_material(kind, rng)
