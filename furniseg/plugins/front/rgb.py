"""The front found from the colour image alone: line quads ranked by a learned scorer.

The furniture's front is bounded by four long straight edges: two near-vertical ones (the
camera has no roll, so a piece's vertical edges stay within a few tens of degrees of the
image's vertical, whatever its pitch) and two more horizontal ones (turned by up to the
view's yaw). Line segments (OpenCV's LSD, on the image scaled to ``work_side`` px) are
merged into lines, the ``lines`` longest of each kind are kept (the image's borders
too: furniture cut by the frame), and every pair of vertical lines with every pair of
horizontal lines makes a candidate quad (its corners the lines' intersections).

Each candidate is described by what tells a front from a picture frame, a window or a gap
between two pieces: how much of each side runs along an image edge of its direction, the
colour step across each side, its size, shape and place in the image, and how much
structure it holds against the ring around it. A gradient-boosted regressor learns the
candidate's IoU with the true front on the training images (``fit``) and the best-scoring
candidate is the front. Nothing is learned from a test image.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import cv2
import numpy as np
from numba import njit

from furniseg.core.errors import ConfigError
from furniseg.core.geometry import box_iou, quad_iou
from furniseg.core.types import Sample
from furniseg.ops.boxes import box_sums, integral
from furniseg.ops.images import percentile
from furniseg.ops.trees import fit_boosting, flatten_boosting, raw_predict

N_ALONG = 24  # points sampled along each side
# what the depth finder gives the line quads: its quads, and the mask of the readings on the
# first front's plane (None without one)
Prior = tuple[Sequence[np.ndarray], np.ndarray | None]


class LineQuads:
    """Candidate front quads from an image's lines, and the scorer that ranks them. The
    scorer (a fitted regressor's flattened trees, :mod:`furniseg.ops.trees`) is the
    caller's learned state, passed to :meth:`find`."""

    def __init__(
        self,
        work_side: int = 320,
        lines: int = 12,
        min_len: float = 0.05,
        min_score: float = 0.3,
        power: float = 6.0,
        negatives: int = 400,
        screen: int = 40,
        keep: int = 300,
        mirror: bool = True,
        seed: int = 0,
    ) -> None:
        self.mirror = mirror
        self.screen = screen
        self.keep = keep
        self.work_side = work_side
        self.lines = lines
        self.min_len = min_len
        self.min_score = min_score
        self.power = power
        self.negatives = negatives
        self.seed = seed

    def candidates(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        prior: Prior | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(quads (M, 4, 2) in image pixels, features (M, F)) of an image; with ``depth``
        (metres) the sides' depth steps are described too, and with ``prior`` (the depth
        finder's quads, image pixels, and the mask of the readings on its front's plane)
        each candidate's overlap with the quads and how much of the plane lies just inside
        and just outside each side."""
        h, w = rgb.shape[:2]
        scale = self.work_side / max(h, w)
        small = cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
        sh, sw = small.shape[:2]
        gray = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
        segs = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD).detect(gray)[0]
        segs = np.zeros((0, 4)) if segs is None else segs.reshape(-1, 4).astype(np.float64)
        vert, horiz = _lines(segs, self.min_len * max(sh, sw), self.lines, sw, sh)
        quads, idx = _quads(vert, horiz, sw, sh)
        if not len(quads):
            return np.zeros((0, 4, 2)), np.zeros((0, 1))
        z = on = None
        if depth is not None:
            z = cv2.resize(
                np.nan_to_num(np.asarray(depth, np.float32)),
                (sw, sh),
                interpolation=cv2.INTER_NEAREST,
            )
        quads_prior = None
        if prior is not None:
            quads_prior, plane = prior
            on = np.zeros((sh, sw), np.float32)
            if plane is not None:
                on = cv2.resize(plane.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
        feats = _features(quads, idx, vert, horiz, small, gray, z, quads_prior, scale, on)
        return quads / scale, feats

    def fit(
        self,
        samples: Sequence[Sample],
        depth: bool = False,
        prior: Callable[[Sample], Prior] | None = None,
    ) -> dict[str, np.ndarray] | None:
        """The scorer: a gradient-boosted regressor of a candidate's IoU with the true front
        (raised to ``power``, so that the near-right candidates stand out from the roughly
        right ones), learned on every candidate above IoU 0.5 and ``negatives`` others per
        training image and, with ``mirror``, per its mirror image; with ``depth``, from the
        depth steps too, and with ``prior`` (a sample's depth-finder quads and plane mask)
        from those. None without training images that have a ``front_quad``."""
        rng = np.random.default_rng(self.seed)
        xs, ys = [], []
        views = [m for s in samples for m in ((s, mirrored(s)) if self.mirror else (s,))]
        for s in views:
            if s.front_quad is None:
                continue
            z = s.depth if depth else None
            quads, feats = self.candidates(s.rgb, z, prior(s) if prior is not None else None)
            if not len(quads):
                continue
            iou = np.array([quad_iou(q, s.front_quad) for q in quads])
            rest = np.flatnonzero(iou <= 0.5)
            pick = np.r_[
                np.flatnonzero(iou > 0.5),
                rng.choice(rest, min(len(rest), self.negatives), replace=False),
            ]
            xs.append(feats[pick])
            ys.append(iou[pick] ** self.power)
        if not xs:
            return None
        model = fit_boosting(
            np.concatenate(xs),
            np.concatenate(ys),
            regressor=True,
            max_iter=250,
            learning_rate=0.08,
            max_leaf_nodes=31,
            random_state=self.seed,
        )
        flat = flatten_boosting(model)
        flat["n_features"] = np.array(xs[0].shape[1])
        return flat

    def find(
        self,
        rgb: np.ndarray,
        scorer: dict[str, np.ndarray] | None,
        depth: np.ndarray | None = None,
        prior: Prior | None = None,
    ) -> np.ndarray | None:
        """The best-scoring candidate quad (image pixels, TL TR BR BL, clipped to the
        image); None without a scorer or when no candidate's predicted IoU reaches
        ``min_score``."""
        if scorer is None:
            return None
        quads, feats = self.candidates(rgb, depth, prior)
        if not len(quads):
            return None
        want = int(scorer.get("n_features", feats.shape[1]))
        if want != feats.shape[1]:
            raise ConfigError(
                f"front=auto: the line quads' scorer reads {want} features, these "
                f"candidates have {feats.shape[1]} (a scorer fitted with depth used without, "
                "or by another furniseg: refit it)"
            )
        # the first ``screen`` trees pick the ``keep`` most promising, all trees the best
        part = dict(scorer, roots=scorer["roots"][: self.screen])
        top = np.argsort(-raw_predict(part, feats)[:, 0])[: self.keep]
        score = np.full(len(quads), -np.inf)
        score[top] = raw_predict(scorer, feats[top])[:, 0]
        best = int(np.argmax(score))
        if score[best] < self.min_score**self.power:
            return None
        h, w = rgb.shape[:2]
        q = quads[best]
        return np.c_[np.clip(q[:, 0], 0, w), np.clip(q[:, 1], 0, h)]


def mirrored(s: Sample) -> Sample:
    """The sample mirrored left to right: image, depth, front quad (still TL TR BR BL) and
    the intrinsics' principal point (the annotations the finder does not read are dropped)."""
    w = s.width
    quad = None
    if s.front_quad is not None:
        q = np.asarray(s.front_quad, dtype=np.float64).copy()
        q[:, 0] = w - q[:, 0]
        quad = q[[1, 0, 3, 2]]
    meta = dict(s.meta)
    k = meta.get("intrinsics")
    if isinstance(k, dict) and "cx" in k:
        meta["intrinsics"] = dict(k, cx=w - float(k["cx"]))
    depth = None if s.depth is None else np.ascontiguousarray(s.depth[:, ::-1])
    return Sample(
        id=s.id,
        stem=f"{s.stem}~mirror",
        rgb=np.ascontiguousarray(s.rgb[:, ::-1]),
        depth=depth,
        front_quad=quad,
        meta=meta,
    )


# --- lines ------------------------------------------------------------------------------


def _lines(
    segs: np.ndarray, min_len: float, k: int, w: int, h: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The ``k`` longest merged near-vertical and near-horizontal lines, each as
    (a, b, c) with a x + b y = c and (a, b) a unit normal, plus the image's borders."""
    d = segs[:, 2:] - segs[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length >= min_len
    segs, d, length = segs[keep], d[keep], length[keep]
    ang = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180.0  # 0 horizontal, 90 vertical
    is_v = np.abs(ang - 90.0) <= 30.0
    is_h = (ang <= 50.0) | (ang >= 130.0)
    vert = _merge(segs[is_v], length[is_v], k)
    horiz = _merge(segs[is_h], length[is_h], k)
    vert += [np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, float(w)])]
    horiz += [np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, float(h)])]
    return vert, horiz


def _merge(segs: np.ndarray, length: np.ndarray, k: int, tol_px: float = 2.5) -> list:
    """Collinear segments merged (longest first: a segment whose both ends lie within
    ``tol_px`` of a line joins it); the ``k`` lines with the most length, refitted."""
    order = np.argsort(-length)
    groups: list[list[int]] = []
    normals: list[np.ndarray] = []
    for i in order:
        p, q = segs[i, :2], segs[i, 2:]
        for g, (a, b, c) in zip(groups, normals, strict=True):
            if abs(a * p[0] + b * p[1] - c) < tol_px and abs(a * q[0] + b * q[1] - c) < tol_px:
                g.append(i)
                break
        else:
            groups.append([i])
            normals.append(_line_of(segs[i : i + 1]))
    total = np.array([length[g].sum() for g in groups]) if groups else np.zeros(0)
    top = np.argsort(-total)[:k]
    return [_line_of(segs[groups[t]]) for t in top]


def _line_of(segs: np.ndarray) -> np.ndarray:
    """The total-least-squares line through the segments' end points, weighted by length."""
    pts = np.r_[segs[:, :2], segs[:, 2:]]
    wts = np.tile(np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]), 2) + 1e-9
    mean = (pts * wts[:, None]).sum(0) / wts.sum()
    cov = ((pts - mean) * wts[:, None]).T @ (pts - mean)
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, 0]
    return np.array([n[0], n[1], float(n @ mean)])


def _quads(vert: list, horiz: list, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """Every left/right pair of vertical lines with every top/bottom pair of horizontal
    ones, as quads (TL TR BR BL, work pixels) that are convex and lie about in the image,
    and each quad's lines (left, right, top, bottom: indices into ``vert`` and ``horiz``)."""
    V, H = np.array(vert), np.array(horiz)
    vx, hy = _mid(V, H, w, h)
    li, ri = np.nonzero(vx[:, None] + 0.08 * w < vx[None, :])
    ti, bi = np.nonzero(hy[:, None] + 0.08 * h < hy[None, :])
    if not len(li) or not len(ti):
        return np.zeros((0, 4, 2)), np.zeros((0, 4), np.int64)
    L, R = V[li][:, None], V[ri][:, None]  # (P, 1, 3)
    T, B = H[ti][None], H[bi][None]  # (1, Q, 3)
    corners = np.stack([_meet(T, L), _meet(T, R), _meet(B, R), _meet(B, L)], axis=2)
    q = corners.reshape(-1, 4, 2)
    idx = np.stack(
        np.broadcast_arrays(li[:, None], ri[:, None], ti[None], bi[None]), axis=-1
    ).reshape(-1, 4)
    ok = np.all(np.isfinite(q), axis=(1, 2))
    m = 0.05 * max(w, h)
    ok &= np.all(
        (q[..., 0] > -m) & (q[..., 0] < w + m) & (q[..., 1] > -m) & (q[..., 1] < h + m), axis=1
    )
    # convex and in order: every turn the same way
    e = np.roll(q, -1, axis=1) - q
    e2 = np.roll(e, -1, axis=1)
    ok &= np.all(e[:, :, 0] * e2[:, :, 1] - e[:, :, 1] * e2[:, :, 0] > 0, axis=1)
    return q[ok], idx[ok]


def _mid(V: np.ndarray, H: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """x of each vertical line at mid-height, y of each horizontal one at mid-width."""
    return (V[:, 2] - V[:, 1] * h / 2) / V[:, 0], (H[:, 2] - H[:, 0] * w / 2) / H[:, 1]


def _meet(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersections of lines ``a`` and ``b`` (broadcast, (..., 3) each) as (..., 2)."""
    det = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (a[..., 2] * b[..., 1] - a[..., 1] * b[..., 2]) / det
        y = (a[..., 0] * b[..., 2] - a[..., 2] * b[..., 0]) / det
    return np.stack([x, y], axis=-1)


# --- features ---------------------------------------------------------------------------


@njit(cache=True)
def _px(v: float, n: int) -> int:
    """The nearest pixel index to ``v`` (halves to even, as ``np.round``), clamped."""
    return min(max(int(np.rint(v)), 0), n - 1)


@njit(cache=True)
def _side_stats(  # noqa: PLR0913
    p0: np.ndarray,
    p1: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    lab: np.ndarray,
    z: np.ndarray,
    on: np.ndarray,
    use_z: bool,
    use_on: bool,
    n_along: int,
) -> np.ndarray:
    """The columns of ``_side_features``, one compiled loop over sides and their points."""
    h, w = gx.shape
    nf = 4 + 2 * use_z + 2 * use_on
    out = np.zeros((p0.shape[0], nf))
    rel = np.empty(n_along)
    for s in range(p0.shape[0]):
        dx, dy = p1[s, 0] - p0[s, 0], p1[s, 1] - p0[s, 1]
        ln = np.hypot(dx, dy) + 1e-9
        nx, ny = dy / ln, -dx / ln
        c_across = c_strong = c_step = 0.0
        n_valid = n_rel = n_far = 0
        on_in = on_out = 0.0
        for k in range(n_along):
            t = (k + 0.5) / n_along
            px, py = p0[s, 0] + dx * t, p0[s, 1] + dy * t
            xi, yi = _px(px, w), _px(py, h)
            across = abs(gx[yi, xi] * nx + gy[yi, xi] * ny)
            c_across += min(across, 1.5)
            c_strong += across > 0.25
            ax, ay, bx, by = px + 3.0 * nx, py + 3.0 * ny, px - 3.0 * nx, py - 3.0 * ny
            valid = 0 <= ax < w and 0 <= ay < h and 0 <= bx < w and 0 <= by < h
            if valid:
                n_valid += 1
                xa, ya, xb, yb = _px(ax, w), _px(ay, h), _px(bx, w), _px(by, h)
                d2 = 0.0
                for c in range(3):
                    diff = lab[ya, xa, c] - lab[yb, xb, c]
                    d2 += diff * diff
                c_step += np.sqrt(d2)
            if use_z:
                za = z[_px(py + 5.0 * ny, h), _px(px + 5.0 * nx, w)]
                zb = z[_px(py - 5.0 * ny, h), _px(px - 5.0 * nx, w)]
                if valid and za > 0 and zb > 0:
                    rel[n_rel] = (za - zb) / max(zb, 1e-3)
                    n_rel += 1
                    n_far += za - zb > 0.03
            if use_on:
                on_in += on[_px(py - 5.0 * ny, h), _px(px - 5.0 * nx, w)]
                on_out += on[_px(py + 5.0 * ny, h), _px(px + 5.0 * nx, w)]
        out[s, 0] = c_across / n_along
        out[s, 1] = c_strong / n_along
        out[s, 2] = c_step / max(n_valid, 1) / 50.0
        out[s, 3] = 1.0 - n_valid / n_along
        col = 4
        if use_z:
            med = 0.0
            if n_rel:
                r = np.sort(rel[:n_rel])
                m = n_rel // 2
                med = r[m] if n_rel % 2 else 0.5 * (r[m - 1] + r[m])
            out[s, col] = min(max(med, -1.0), 1.0)
            out[s, col + 1] = n_far / n_along
            col += 2
        if use_on:
            out[s, col] = on_in / n_along
            out[s, col + 1] = on_out / n_along
    return out


def _side_features(
    p0: np.ndarray,
    p1: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    lab: np.ndarray,
    z: np.ndarray | None,
    on: np.ndarray | None = None,
) -> np.ndarray:
    """(S, F) per side from ``p0`` to ``p1`` ((S, 2) each), read at ``N_ALONG`` points
    along it (each at its nearest pixel): the mean gradient across it, the share of its
    points on a strong edge across it, the mean colour step across it (3 px either side)
    and the share of it on the image's border (where nothing lies outside). With depth
    ``z``, two more: the median relative depth step across it (5 px either side; outside
    farther is positive) and the share of its points where the outside lies 3 cm or more
    behind; with the front plane's mask ``on``, the share of the plane just inside and
    just outside."""
    none = np.zeros((1, 1), np.float32)
    return _side_stats(
        np.ascontiguousarray(p0, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(p1, dtype=np.float64).reshape(-1, 2),
        gx,
        gy,
        lab,
        none if z is None else np.ascontiguousarray(z, dtype=np.float32),
        none if on is None else np.ascontiguousarray(on, dtype=np.float32),
        z is not None,
        on is not None,
        N_ALONG,
    )


def _features(
    quads: np.ndarray,
    idx: np.ndarray,
    vert: list,
    horiz: list,
    rgb: np.ndarray,
    gray: np.ndarray,
    z: np.ndarray | None = None,
    prior: Sequence[np.ndarray] | None = None,
    scale_prior: float = 1.0,
    on: np.ndarray | None = None,
) -> np.ndarray:
    """(M, F): per side (left, right, top, bottom) its side features, their minima and
    means, the nearest parallel line outside each side, key features against the image's
    best, the quad's size, shape and place, and the edge density inside it
    against the ring around it. A side is a line cut by two crossing lines: each is
    described once, for every quad that has it."""
    h, w = gray.shape
    g = gray.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    norm = percentile(np.hypot(gx, gy), 95) + 1e-6
    gx, gy = gx / norm, gy / norm
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
    V, H = np.array(vert), np.array(horiz)
    nv, nh = len(V), len(H)
    # vertical line v cut by horizontal lines a (top) and b (bottom), and vice versa
    vp0 = _meet(H[None, :, None], V[:, None, None])  # (nv, nh, 1, 2)
    vp1 = _meet(H[None, None, :], V[:, None, None])  # (nv, 1, nh, 2)
    vp0, vp1 = np.broadcast_arrays(vp0, vp1)
    hp0 = _meet(V[None, :, None], H[:, None, None])
    hp1 = _meet(V[None, None, :], H[:, None, None])
    hp0, hp1 = np.broadcast_arrays(hp0, hp1)
    used_v = np.zeros((nv, nh, nh), bool)
    used_v[idx[:, 0], idx[:, 2], idx[:, 3]] = True
    used_v[idx[:, 1], idx[:, 2], idx[:, 3]] = True
    used_h = np.zeros((nh, nv, nv), bool)
    used_h[idx[:, 2], idx[:, 0], idx[:, 1]] = True
    used_h[idx[:, 3], idx[:, 0], idx[:, 1]] = True
    nf = 4 + 2 * (z is not None) + 2 * (on is not None)
    fv = np.zeros((nv, nh, nh, nf))
    fv[used_v] = _side_features(vp0[used_v], vp1[used_v], gx, gy, lab, z, on)
    fh = np.zeros((nh, nv, nv, nf))
    fh[used_h] = _side_features(hp0[used_h], hp1[used_h], gx, gy, lab, z, on)
    left = fv[idx[:, 0], idx[:, 2], idx[:, 3]]
    right = fv[idx[:, 1], idx[:, 2], idx[:, 3]]
    top = fh[idx[:, 2], idx[:, 0], idx[:, 1]]
    bottom = fh[idx[:, 3], idx[:, 0], idx[:, 1]]
    sides = np.stack([left, right, top, bottom], axis=1)  # (M, 4, nf)

    integ = integral(cv2.Canny(gray, 50, 150) > 0)
    x0, y0 = quads[..., 0].min(1), quads[..., 1].min(1)
    x1, y1 = quads[..., 0].max(1), quads[..., 1].max(1)
    area = np.abs(_area(quads)) / (w * h)
    dens_in = _box_mean(integ, x0, y0, x1, y1, w, h)
    mx, my = 0.1 * (x1 - x0), 0.1 * (y1 - y0)
    ring = _box_sum(integ, x0 - mx, y0 - my, x1 + mx, y1 + my, w, h) - _box_sum(
        integ, x0, y0, x1, y1, w, h
    )
    ring_area = _box_area(x0 - mx, y0 - my, x1 + mx, y1 + my, w, h) - _box_area(
        x0, y0, x1, y1, w, h
    )
    dens_ring = ring / np.maximum(ring_area, 1.0)
    side_len = np.hypot(*(np.roll(quads, -1, axis=1) - quads).transpose(2, 0, 1))  # (M, 4)
    # the nearest parallel line just outside each side (a side panel, a plinth, a cornice),
    # in units of the quad's width or height
    vx, hy = _mid(V, H, w, h)
    qw, qh = np.maximum(x1 - x0, 1.0), np.maximum(y1 - y0, 1.0)
    gap_v = vx[None, :] - vx[:, None]  # (nv, nv): how far line j lies right of line i
    gap_h = hy[None, :] - hy[:, None]
    big = 1e9
    out_l = np.where(gap_v < -0.5, -gap_v, big).min(1)[idx[:, 0]] / qw
    out_r = np.where(gap_v > 0.5, gap_v, big).min(1)[idx[:, 1]] / qw
    out_t = np.where(gap_h < -0.5, -gap_h, big).min(1)[idx[:, 2]] / qh
    out_b = np.where(gap_h > 0.5, gap_h, big).min(1)[idx[:, 3]] / qh
    outside = np.minimum(np.c_[out_l, out_r, out_t, out_b], 2.0)
    # each candidate against the best of its image
    key = np.c_[sides[:, :, 0].min(1), sides[:, :, 0].mean(1), sides[:, :, 2].min(1), area]
    rel = key / np.maximum(key.max(axis=0, keepdims=True), 1e-6)
    extra = []
    if z is not None:  # the weakest side's depth step
        extra = [sides[:, :, 4].min(1), sides[:, :, 5].min(1)]
    if prior is not None:  # the best overlap with the depth finder's quads (their boxes)
        near = np.zeros(len(quads))
        if len(prior):
            q = np.asarray(prior, dtype=np.float64) * scale_prior
            boxes = np.c_[
                q[:, :, 0].min(1), q[:, :, 1].min(1), q[:, :, 0].max(1), q[:, :, 1].max(1)
            ]
            near = box_iou(np.c_[x0, y0, x1, y1], boxes).max(axis=1)
        extra.append(near)
    if on is not None:  # the side least on the plane inside, and most on it outside
        extra += [sides[:, :, -2].min(1), sides[:, :, -1].max(1)]
    head = np.column_stack(extra) if extra else np.zeros((len(quads), 0))
    return np.c_[
        head, outside, rel,
        sides.reshape(len(quads), -1),  # 16
        sides[:, :, 0].min(1), sides[:, :, 0].mean(1), sides[:, :, 1].min(1), sides[:, :, 2].min(1),
        area, (x1 - x0) / w, (y1 - y0) / h, (x0 + x1) / (2 * w), (y0 + y1) / (2 * h), y1 / h,
        dens_in, dens_ring, dens_in - dens_ring,
        side_len[:, 0] / np.maximum(side_len[:, 2], 1e-6),
        side_len[:, 3] / np.maximum(side_len[:, 1], 1e-6),
    ]  # fmt: skip


def _area(q: np.ndarray) -> np.ndarray:
    x, y = q[..., 0], q[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


def _clipbox(x0, y0, x1, y1, w, h):
    return (
        np.clip(np.round(x0), 0, w).astype(np.int64),
        np.clip(np.round(y0), 0, h).astype(np.int64),
        np.clip(np.round(x1), 0, w).astype(np.int64),
        np.clip(np.round(y1), 0, h).astype(np.int64),
    )


def _box_sum(integ, x0, y0, x1, y1, w, h) -> np.ndarray:
    a, b, c, d = _clipbox(x0, y0, x1, y1, w, h)
    return box_sums(integ, b, d, a, c)


def _box_area(x0, y0, x1, y1, w, h) -> np.ndarray:
    a, b, c, d = _clipbox(x0, y0, x1, y1, w, h)
    return ((c - a) * (d - b)).astype(np.float64)


def _box_mean(integ, x0, y0, x1, y1, w, h) -> np.ndarray:
    return _box_sum(integ, x0, y0, x1, y1, w, h) / np.maximum(_box_area(x0, y0, x1, y1, w, h), 1.0)
