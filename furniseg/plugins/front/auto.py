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

Without depth the front is found in the colour image (:mod:`furniseg.plugins.front.rgb`:
line quads ranked by a scorer learned in ``fit_samples`` on the training fronts). An image
in which nothing qualifies gets the whole image and a note saying why.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from furniseg.core.errors import ConfigError
from furniseg.core.geometry import quad_iou
from furniseg.core.interfaces import FrontFinder
from furniseg.core.metric import Intrinsics, refit_plane
from furniseg.core.registry import FRONT
from furniseg.core.types import Found, Sample
from furniseg.ops.depth import inlier_counts
from furniseg.plugins.front import shipped
from furniseg.plugins.front.rgb import LineQuads


@FRONT.register("auto")
class AutoFront(FrontFinder):
    def __init__(
        self,
        long_side: int = 500,
        use_depth: bool = False,
        step: int = 3,
        band_m: float = 0.02,
        noise_k: float = 1.5,
        max_planes: int = 5,
        iterations: int = 200,
        max_tilt_deg: float = 52.0,
        max_up: float = 0.7,
        min_share: float = 0.03,
        min_fill: float = 0.5,
        min_side_m: float = 0.2,
        second_share: float = 0.25,
        close_m: float = 0.1,
        seed: int = 0,
        rgb: dict | None = None,
        lines_with_depth: bool = True,
        pretrained: bool = True,
        scorer_from: str = "fold",
    ) -> None:
        if scorer_from not in ("fold", "shipped"):
            raise ConfigError(f"front.scorer_from: {scorer_from!r}; one of: fold, shipped")
        self.scorer_from = scorer_from
        self.lines_with_depth = lines_with_depth
        self.pretrained = pretrained
        self.long_side = long_side
        self.rgb = dict(rgb or {})
        self._lines = LineQuads(**self.rgb)
        self.scorer_: dict[str, np.ndarray] | None = None
        self.use_depth = use_depth
        self.step = step
        self.band_m = band_m
        self.noise_k = noise_k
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

    def fit_samples(self, samples: Sequence[Sample]) -> AutoFront:
        """Learn the line quads' scorer on the training images' fronts: from colour alone
        without depth; with depth (``lines_with_depth``) from the sides' depth steps and
        the depth finder's quads too. With depth and ``lines_with_depth=false``, or with
        ``scorer_from="shipped"`` (the scorer shipped with furniseg is used instead): nothing."""
        if self.scorer_from == "shipped":
            self.scorer_ = None
        elif not self.use_depth:
            self.scorer_ = self._lines.fit(samples)
        elif self.lines_with_depth:
            self.scorer_ = self._lines.fit(samples, depth=True, prior=self._depth_quads)
        else:
            self.scorer_ = None
        return self

    def _depth_quads(self, sample: Sample) -> tuple[list[np.ndarray], np.ndarray | None]:
        if sample.depth is None:
            return [], None
        found, plane = self._from_depth(sample)
        return found.quads, plane

    def _scorer(self, depth: bool) -> dict[str, np.ndarray] | None:
        """The fitted scorer, else (``pretrained``, or ``scorer_from="shipped"``) the one
        shipped with furniseg."""
        if self.scorer_ is not None:
            return self.scorer_
        if not self.pretrained and self.scorer_from != "shipped":
            return None
        return shipped.load(depth)

    def find(self, sample: Sample) -> Found:
        if self.use_depth and sample.depth is not None:
            found, plane = self._from_depth(sample)
            scorer = self._scorer(depth=True) if self.lines_with_depth else None
            if scorer is None:
                return found
            quad = self._lines.find(sample.rgb, scorer, sample.depth, (found.quads, plane))
            if quad is None:
                return found
            # the line quad stands for the depth quad it overlaps most; the others stay, in
            # their order (it may overlap none: the depth finder took a neighbour or a fragment)
            overlap = [quad_iou(q, quad) for q in found.quads]
            drop = int(np.argmax(overlap)) if overlap else -1
            return Found([quad, *(q for i, q in enumerate(found.quads) if i != drop)])
        scorer = self._scorer(depth=False)
        quad = self._lines.find(sample.rgb, scorer)
        if quad is None:
            why = "not fitted" if scorer is None else "no quad in the image's lines"
            return Found([], f"front=auto: {why}, the whole image is the front")
        return Found([quad])

    # --- depth ------------------------------------------------------------------------

    def _planes(
        self, pts: np.ndarray, valid: np.ndarray, band: np.ndarray, rng: np.random.Generator
    ) -> list:
        """(normal, offset, inlier mask) of the planes peeled off one after another, the
        vertical ones facing the camera only; every reading belongs to the plane it lies
        nearest to (in units of its band), so the floor's line at the foot of a front
        stays the floor's."""
        remaining = valid.copy()
        n_valid = int(valid.sum())
        found = []
        for _ in range(self.max_planes):
            idx = np.flatnonzero(remaining)
            if idx.size < max(50, self.min_share * n_valid):
                break
            pick = rng.choice(idx, min(idx.size, 3000), replace=False)
            sub, sub_band = pts[pick], band[pick]
            # every hypothesis at once: three readings each, their plane, its inliers
            tri = sub[rng.integers(0, len(sub), (self.iterations, 3))]
            nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            norm = np.linalg.norm(nrm, axis=1)
            ok = norm > 1e-12
            if not ok.any():
                break
            nrm = nrm[ok] / norm[ok, None]
            offs = np.einsum("ij,ij->i", nrm, tri[ok, 0])
            counts = inlier_counts(sub, nrm, offs, sub_band)
            b = int(np.argmax(counts))
            n, off = nrm[b], float(offs[b])
            near = remaining & (np.abs(pts @ n - off) < band)
            if near.sum() < 50:
                break
            n, off = refit_plane(pts[near])
            resid = np.abs(pts @ n - off) / band
            remaining &= ~(resid < 1.0)
            found.append((n, off, resid))
        if not found:
            return []
        resid = np.stack([r for _, _, r in found])
        owner = np.where(valid & (resid.min(axis=0) < 1.0), resid.argmin(axis=0), -1)
        cos_tilt = np.cos(np.radians(self.max_tilt_deg))
        return [
            (n, off, owner == i)
            for i, (n, off, _) in enumerate(found)
            if -n[2] >= cos_tilt and abs(n[1]) <= self.max_up
        ]

    def _from_depth(self, sample: Sample) -> tuple[Found, np.ndarray | None]:
        """The fronts found in the depth, and the readings on the first front's plane (a
        mask the image's size; None without a front)."""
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
        # the band grows with the sensor's noise, about 2.85 mm x z^2 for a Kinect-like camera
        band = self.band_m + self.noise_k * 0.00285 * np.where(valid, z, 0.0) ** 2
        planes = self._planes(pts, valid, band, rng)
        cands = []
        for p, (n, off, inl) in enumerate(planes):
            zm = float(np.median(z[inl]))
            cell_m = s * zm / k.fx
            kk = max(3, int(round(self.close_m / max(cell_m, 1e-6))) | 1)
            mask = cv2.morphologyEx(
                inl.reshape(gh, gw).astype(np.uint8),
                cv2.MORPH_CLOSE,
                cv2.getStructuringElement(cv2.MORPH_RECT, (kk, kk)),
            )
            mask = _fill_holes(mask)
            n_lab, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
            for c in range(1, n_lab):
                area = int(stats[c, cv2.CC_STAT_AREA])
                if area < self.min_share * gh * gw:
                    continue
                part = (lab == c).ravel()
                x, y, bw, bh = stats[c, :4]
                sides = sum(bool(b) for b in (x <= 1, y <= 1, x + bw >= gw - 1, y + bh >= gh - 1))
                if sides >= 3:  # a wall or floor filling the view, not a piece of furniture
                    continue
                # the filled part: open shelves and glass enclosed by the front count
                rect, fill = self._rectangle(part, rays, n, off, k, cell_m)
                if rect is None:
                    continue
                cands.append(
                    {
                        "plane": p,
                        "area": area,
                        "fill": fill,
                        "border": bool(sides),
                        "z": float(np.median(z[part & inl])),
                        "quad": rect,
                    }
                )
        cands = [c for c in cands if c["fill"] >= self.min_fill]
        # the background: a candidate whose quad holds a nearer candidate's centre (the
        # wall behind the furniture, the floor-standing piece behind a small one)
        fore = [c for c in cands if not any(_behind(c, o) for o in cands if o is not c)]
        if not fore:
            return Found([], "front=auto: no vertical plane facing the camera in the depth"), None
        # a part running off the image is the wall or floor around the furniture, unless
        # nothing else is there (then the furniture itself is cut by the frame)
        inside = [c for c in fore if not c["border"]] or fore
        pick = max(inside, key=lambda c: c["area"])
        same = [
            c
            for c in cands
            if c["plane"] == pick["plane"]
            and c is not pick
            and c["area"] >= self.second_share * pick["area"]
        ]
        same.sort(key=lambda c: -c["area"])
        on = planes[pick["plane"]][2].reshape(gh, gw).astype(np.uint8)
        on = cv2.resize(on, (gw * s, gh * s), interpolation=cv2.INTER_NEAREST)[:h, :w]
        on = np.pad(on, ((0, h - on.shape[0]), (0, w - on.shape[1])), mode="edge")
        return Found([pick["quad"]] + [c["quad"] for c in same]), on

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
        # bins as wide as the farthest readings' cells, twice over: a front seen at an
        # angle is sampled more sparsely on its far side
        z_far = float(np.percentile(on[:, 2], 98))
        bin_m = 2.0 * cell_m * max(z_far / max(float(np.median(on[:, 2])), 1e-6), 1.0)
        ext_a, ext_b = _extent(a, bin_m), _extent(b, bin_m)
        if ext_a is None or ext_b is None:
            return None, 0.0
        (a0, a1), (b0, b1) = ext_a, ext_b
        # cells of the part over the rectangle's area, in cells at the part's own distances
        cells = np.sum((on[:, 2] * cell_m / max(float(np.median(on[:, 2])), 1e-6)) ** 2)
        fill = min(1.0, float(cells) / ((a1 - a0) * (b1 - b0)))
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


def _behind(c: dict, other: dict) -> bool:
    """Whether candidate ``c`` lies behind ``other``: farther, and its quad holds the
    other's centre."""
    if c["z"] <= other["z"] + 0.05:
        return False
    centre = other["quad"].mean(axis=0).astype(np.float32)
    inside = cv2.pointPolygonTest(
        c["quad"].astype(np.float32).reshape(-1, 1, 2), tuple(map(float, centre)), False
    )
    return inside >= 0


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
