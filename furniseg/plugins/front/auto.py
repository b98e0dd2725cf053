"""``front=auto``: the front found from the image itself (docs/front.md).

With depth: the furniture's front is the nearest large vertical plane facing the camera.
The depth readings (every ``step``-th pixel) are back-projected with the image's
intrinsics (``meta["intrinsics"]``, else the documented default) and planes are peeled off
by RANSAC one after another (``max_planes``), each kept only when it is vertical (its
normal within ``max_tilt_deg`` of the optical axis and less than ``max_up`` along the
image's vertical: the floor and a worktop are not fronts, whatever the camera's pitch).
Each plane's readings within ``band_m`` make a mask; gaps, handles and open shelves are
closed and filled, and each connected part large enough (``min_share`` of the image) is a
candidate. A candidate's extent is a rectangle on its plane, axis-aligned with the plane's
horizontal (the camera has no roll), over the span its readings occupy densely (a stray
reading or a strip of floor beside it does not widen it). The front is the nearest
candidate that fills at least ``min_fill`` of its rectangle (the wall around the furniture
fills little of its own: the furniture is a hole in it, and lies in front of it); other
parts of the same plane at least ``second_share`` of its size are further fronts (a row of
units with a gap between them). The rectangle's corners
are projected into the image: the quad, as a given one would be.

Without depth the whole image is the front, with a note saying so; an image in which no
plane qualifies gets the whole image and a note too.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.interfaces import FrontFinder
from furniseg.core.metric import Intrinsics
from furniseg.core.registry import FRONT
from furniseg.core.types import Found, Sample


@FRONT.register("auto")
class AutoFront(FrontFinder):
    def __init__(
        self,
        long_side: int = 500,
        use_depth: bool = False,
        step: int = 2,
        band_m: float = 0.025,
        max_planes: int = 5,
        iterations: int = 200,
        max_tilt_deg: float = 65.0,
        max_up: float = 0.7,
        min_share: float = 0.03,
        min_fill: float = 0.5,
        min_side_m: float = 0.2,
        second_share: float = 0.25,
        close_m: float = 0.1,
        seed: int = 0,
    ) -> None:
        self.long_side = long_side
        self.use_depth = use_depth
        self.step = step
        self.band_m = band_m
        self.max_planes = max_planes
        self.iterations = iterations
        self.max_tilt_deg = max_tilt_deg
        self.max_up = max_up
        self.min_share = min_share
        self.min_fill = min_fill
        self.min_side_m = min_side_m
        self.second_share = second_share
        self.close_m = close_m
        self.seed = seed

    def find(self, sample: Sample) -> Found:
        if not self.use_depth or sample.depth is None:
            return Found([], "front=auto: no depth, the whole image is the front")
        return self._from_depth(sample)

    # --- depth ------------------------------------------------------------------------

    def _planes(self, pts: np.ndarray, valid: np.ndarray, rng: np.random.Generator) -> list:
        """(normal, offset, inlier mask over all points) of the vertical planes facing the
        camera, peeled off one after another."""
        cos_tilt = np.cos(np.radians(self.max_tilt_deg))
        remaining = valid.copy()
        n_valid = int(valid.sum())
        out = []
        for _ in range(self.max_planes):
            idx = np.flatnonzero(remaining)
            if idx.size < max(50, self.min_share * n_valid):
                break
            sub = pts[rng.choice(idx, min(idx.size, 3000), replace=False)]
            best, best_n = None, 0
            for _ in range(self.iterations):
                a, b, c = sub[rng.choice(len(sub), 3, replace=False)]
                n = np.cross(b - a, c - a)
                norm = np.linalg.norm(n)
                if norm < 1e-12:
                    continue
                n = n / norm
                if n[2] > 0:
                    n = -n
                if -n[2] < cos_tilt or abs(n[1]) > self.max_up:
                    continue
                count = int(np.sum(np.abs(sub @ n - a @ n) < self.band_m))
                if count > best_n:
                    best, best_n = (n, float(a @ n)), count
            if best is None:
                break
            n, off = best
            near = remaining & (np.abs(pts @ n - off) < self.band_m)
            if near.sum() < 50:
                break
            centre = pts[near].mean(axis=0)
            _, _, vt = np.linalg.svd(pts[near] - centre, full_matrices=False)
            n = vt[-1] if vt[-1][2] < 0 else -vt[-1]
            off = float(n @ centre)
            inl = valid & (np.abs(pts @ n - off) < self.band_m)
            remaining &= ~inl
            if -n[2] >= cos_tilt and abs(n[1]) <= self.max_up:
                out.append((n, off, inl))
        return out

    def _from_depth(self, sample: Sample) -> Found:
        h, w = sample.height, sample.width
        self._size = (h, w)
        s = max(1, int(self.step))
        k = Intrinsics.of(sample.meta, w, h)
        d = np.asarray(sample.depth, dtype=np.float64)[::s, ::s]
        gh, gw = d.shape
        jj, ii = np.meshgrid(np.arange(gw) * s + s / 2, np.arange(gh) * s + s / 2)
        rays = k.rays(np.c_[jj.ravel(), ii.ravel()])
        z = d.ravel()
        valid = np.isfinite(z) & (z > 0)
        pts = rays * np.where(valid, z, 0.0)[:, None]
        rng = np.random.default_rng(self.seed)
        planes = self._planes(pts, valid, rng)
        cands = []
        for p, (n, off, inl) in enumerate(planes):
            zm = float(np.median(z[inl]))
            cell_m = s * zm / k.fx
            kk = max(3, int(round(self.close_m / max(cell_m, 1e-6))) | 1)
            # stray readings that cross the band (noise, the floor's line) go first
            mask = cv2.morphologyEx(inl.reshape(gh, gw).astype(np.uint8), cv2.MORPH_OPEN, _K3)
            mask = cv2.morphologyEx(
                mask, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (kk, kk))
            )
            mask = _fill_holes(mask)
            n_lab, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
            for c in range(1, n_lab):
                area = int(stats[c, cv2.CC_STAT_AREA])
                if area < self.min_share * gh * gw:
                    continue
                part = (lab == c).ravel()
                # the filled part: open shelves and glass enclosed by the front count
                rect, fill = self._rectangle(part, rays, n, off, k, cell_m)
                if rect is None:
                    continue
                cands.append(
                    {
                        "plane": p,
                        "area": area,
                        "fill": fill,
                        "z": float(np.median(z[part & inl])),
                        "quad": rect,
                    }
                )
        cands = [c for c in cands if c["fill"] >= self.min_fill]
        if not cands:
            return Found([], "front=auto: no vertical plane facing the camera in the depth")
        pick = min(cands, key=lambda c: c["z"])
        same = [
            c
            for c in cands
            if c["plane"] == pick["plane"]
            and c is not pick
            and c["area"] >= self.second_share * pick["area"]
        ]
        same.sort(key=lambda c: -c["area"])
        return Found([pick["quad"]] + [c["quad"] for c in same])

    def _rectangle(
        self,
        part: np.ndarray,
        rays: np.ndarray,
        n: np.ndarray,
        off: float,
        k: Intrinsics,
        cell_m: float,
    ) -> tuple[np.ndarray | None, float]:
        """The part's rectangle on the plane, projected into the image (TL TR BR BL), and
        the share of the rectangle's cells the part fills."""
        r = rays[part]
        if len(r) < 20:
            return None, 0.0
        on = r * (off / (r @ n))[:, None]  # readings moved onto the plane along their rays
        xp = np.array([1.0, 0.0, 0.0]) - n[0] * n
        xp /= np.linalg.norm(xp)
        yp = np.cross(n, xp)
        if yp[1] < 0:
            yp = -yp
        a, b = on @ xp, on @ yp
        ext_a, ext_b = _extent(a, cell_m), _extent(b, cell_m)
        if ext_a is None or ext_b is None:
            return None, 0.0
        (a0, a1), (b0, b1) = ext_a, ext_b
        fill = min(1.0, len(r) * cell_m**2 / ((a1 - a0) * (b1 - b0)))
        base = off * n
        corners = np.array(
            [base + u * xp + v * yp for u, v in ((a0, b0), (a1, b0), (a1, b1), (a0, b1))]
        )
        if (corners[:, 2] <= 0).any() or min(a1 - a0, b1 - b0) < self.min_side_m:
            return None, 0.0
        uv = np.c_[
            k.fx * corners[:, 0] / corners[:, 2] + k.cx, k.fy * corners[:, 1] / corners[:, 2] + k.cy
        ]
        h, w = self._size
        return np.c_[np.clip(uv[:, 0], 0, w), np.clip(uv[:, 1], 0, h)], fill


_K3 = np.ones((3, 3), np.uint8)


def _extent(x: np.ndarray, cell: float, share: float = 0.3) -> tuple[float, float] | None:
    """The span of coordinates ``x`` (metres on the plane) that the part occupies densely:
    the longest run of ``cell``-wide bins holding at least ``share`` of the typical bin's
    readings (a stray reading or a thin strip beside the front does not widen it)."""
    lo = float(x.min())
    idx = np.floor((x - lo) / cell).astype(np.int64)
    counts = np.bincount(idx)
    if not (counts > 0).any():
        return None
    ok = counts >= share * np.median(counts[counts > 0])
    best, run, start, best_start = 0, 0, 0, 0
    for i, v in enumerate(ok):
        if v:
            if run == 0:
                start = i
            run += 1
            if run > best:
                best, best_start = run, start
        else:
            run = 0
    if best == 0:
        return None
    return lo + best_start * cell, lo + (best_start + best) * cell


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    """The mask with every region it encloses filled (open shelves, glass, missing readings)."""
    h, w = mask.shape
    pad = np.zeros((h + 2, w + 2), np.uint8)
    pad[1:-1, 1:-1] = mask
    flood = pad.copy()
    cv2.floodFill(flood, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 1)
    return (pad | (1 - flood))[1:-1, 1:-1].astype(np.uint8)
