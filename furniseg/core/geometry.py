"""Boxes, IoU and the rectification of the front face.

Coordinates are continuous pixel coordinates (pixel (i, j) covers [j, j+1) x [i, i+1));
OpenCV's warps put pixel centres at integer coordinates, hence the half-pixel shifts.
"""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.errors import InputError
from furniseg.core.types import Front, Sample

_HALF = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
_MIN_CORNER_DEG = 5.0
_MINUS_HALF = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])


def box_area(boxes: np.ndarray) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)


def box_intersection(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(Na, Nb) intersection areas."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    return np.clip(iw, 0, None) * np.clip(ih, 0, None)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(Na, Nb) intersection over union; 0 where both boxes are empty."""
    inter = box_intersection(a, b)
    union = box_area(a)[:, None] + box_area(b)[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def moved_boxes(boxes: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """(N, 4) boxes with each side (x0, y0, x1, y1) moved by ``frac`` ((N, 4)) times the
    box's width or height; each stays at least 2 px wide and high."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    size = np.c_[b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]][:, [0, 1, 0, 1]]
    out = b + np.asarray(frac, dtype=np.float64).reshape(-1, 4) * size
    out[:, 2:] = np.maximum(out[:, 2:], out[:, :2] + 2.0)
    return out


def xywh_to_xyxy(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    return np.stack([b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]], axis=1)


def xyxy_to_xywh(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    return np.stack([b[:, 0], b[:, 1], b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], axis=1)


def whole_image_quad(width: int, height: int) -> np.ndarray:
    return np.array([[0, 0], [width, 0], [width, height], [0, height]], dtype=np.float64)


def check_quad(quad: np.ndarray, width: int, height: int, where: str = "front quad") -> np.ndarray:
    """A quad (TL, TR, BR, BL) must be finite, inside the image (1 px slack) and convex
    with a consistent orientation (so it is not self-intersecting)."""
    q = np.asarray(quad, dtype=np.float64)
    if q.shape != (4, 2) or not np.all(np.isfinite(q)):
        raise InputError(f"{where}: expected 4 finite [x, y] corners (TL TR BR BL), got {quad!r}")
    if (
        (q[:, 0] < -1).any()
        or (q[:, 0] > width + 1).any()
        or (q[:, 1] < -1).any()
        or (q[:, 1] > height + 1).any()
    ):
        raise InputError(f"{where}: corners {q.tolist()} lie outside the {width}x{height} image")
    edges = np.roll(q, -1, axis=0) - q
    cross = (
        edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
        - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    )
    if not (np.all(cross > 0) or np.all(cross < 0)):
        raise InputError(
            f"{where}: corners {q.tolist()} are self-intersecting or not convex (order TL TR BR BL)"
        )
    if cv2.contourArea(q.astype(np.float32)) < 16:
        raise InputError(f"{where}: the quad {q.tolist()} is degenerate (area < 16 px)")
    # nearly collinear corners make the homography ill-conditioned (corners no longer map
    # onto the rectangle); a real front seen in perspective is far from that
    sides = np.linalg.norm(edges, axis=1)
    if sides.min() < 2.0:
        raise InputError(f"{where}: the quad {q.tolist()} has a side shorter than 2 px")
    prev = -np.roll(edges, 1, axis=0)
    cos = np.einsum("ij,ij->i", edges, prev) / (sides * np.roll(sides, 1))
    angles = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    if angles.min() < _MIN_CORNER_DEG or angles.max() > 180.0 - _MIN_CORNER_DEG:
        raise InputError(
            f"{where}: the quad {q.tolist()} has a corner angle of "
            f"{angles.min():.1f} deg; corners must be between {_MIN_CORNER_DEG:g} and "
            f"{180 - _MIN_CORNER_DEG:g} deg"
        )
    return q


def front_size(quad: np.ndarray, long_side: int) -> tuple[int, int]:
    """(h, w) of the rectified front: the quad's mean side lengths, longer side = long_side."""
    q = np.asarray(quad, dtype=np.float64)
    w = 0.5 * (np.linalg.norm(q[1] - q[0]) + np.linalg.norm(q[2] - q[3]))
    h = 0.5 * (np.linalg.norm(q[3] - q[0]) + np.linalg.norm(q[2] - q[1]))
    s = long_side / max(w, h, 1e-9)
    return max(int(round(h * s)), 1), max(int(round(w * s)), 1)


def rectify(sample: Sample, long_side: int = 500, use_depth: bool = False) -> Front:
    """Warp the sample's front quad to an upright ``long_side`` rectangle (Front)."""
    quad = sample.front_quad
    if quad is None:
        quad = whole_image_quad(sample.width, sample.height)
    quad = check_quad(
        quad, sample.width, sample.height, where=f"{sample.file_name or sample.stem}: front_quad"
    )
    fh, fw = front_size(quad, long_side)
    dst = np.array([[0, 0], [fw, 0], [fw, fh], [0, fh]], dtype=np.float64)
    H = cv2.getPerspectiveTransform(quad.astype(np.float32), dst.astype(np.float32)).astype(
        np.float64
    )
    M = _MINUS_HALF @ H @ _HALF  # continuous -> OpenCV pixel-centre convention
    rgb = cv2.warpPerspective(
        sample.rgb,
        M,
        (fw, fh),
        flags=cv2.INTER_AREA if fw < sample.width else cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    depth = None
    if use_depth and sample.depth is not None:
        # nearest keeps "no reading" (0) from bleeding into valid depth
        depth = cv2.warpPerspective(
            sample.depth.astype(np.float32),
            M,
            (fw, fh),
            flags=cv2.INTER_NEAREST,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0.0,
        )
    # the annotated boxes are image-space bounds: the front-frame rectangles with exactly
    # those bounds, not the (larger) bounds of the boxes' mapped corners
    gt = boxes_from_image_bounds(sample.boxes, H)
    if len(gt):
        gt[:, [0, 2]] = np.clip(gt[:, [0, 2]], 0, fw)
        gt[:, [1, 3]] = np.clip(gt[:, [1, 3]], 0, fh)
    return Front(
        sample_id=sample.id,
        rgb=rgb,
        depth=depth,
        H=H,
        gt_boxes=gt,
        gt_labels=np.asarray(sample.labels, dtype=np.int64).copy(),
        gt_attrs=[_front_attrs(a, H) for a in sample.attrs],
    )


def _front_attrs(attrs: dict, H: np.ndarray) -> dict:
    """An element's recorded attributes with its handle boxes in front pixels."""
    out = dict(attrs)
    if "handles" in attrs:
        out["handles"] = boxes_from_image_bounds(np.asarray(attrs["handles"]).reshape(-1, 4), H)
    return out


def box_corners(boxes: np.ndarray) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.stack([b[:, [0, 1]], b[:, [2, 1]], b[:, [2, 3]], b[:, [0, 3]]], axis=1)  # (K, 4, 2)


def transform_points(points: np.ndarray, H: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    flat = p.reshape(-1, 2)
    homo = np.c_[flat, np.ones(len(flat))] @ np.asarray(H, dtype=np.float64).T
    out = homo[:, :2] / homo[:, 2:3]
    return out.reshape(p.shape)


def transform_boxes(boxes: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Axis-aligned bounds of boxes mapped through the homography H."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(boxes) == 0:
        return boxes.copy()
    q = transform_points(box_corners(boxes), H)
    return np.concatenate([q.min(axis=1), q.max(axis=1)], axis=1)


def boxes_from_image_bounds(
    bounds: np.ndarray, H: np.ndarray, iterations: int = 20, tol: float = 1e-6
) -> np.ndarray:
    """Front-frame rectangles whose images (through H⁻¹) have exactly the given image-space
    bounds: the inverse of ``front_to_image``'s boxes.

    An annotated box (COCO ``bbox``) is the axis-aligned bound of an element's image. Seen in
    perspective, the element is a tilted quadrilateral, so the bounds of the *box's* mapped
    corners (``transform_boxes``) would be a rectangle larger than the element on every
    slanted side -- enough to push a thin drawer's IoU with itself below 0.65 at a 10 %
    keystone. Each rectangle is solved from its four bounds by Newton's method (numerical
    Jacobian, ``iterations`` at most), starting from those bounds; a box that does not
    converge to within 0.5 px, or degenerates, keeps them. Without perspective (a scaled,
    shifted front) the bounds are already exact and nothing is iterated."""
    b = np.asarray(bounds, dtype=np.float64).reshape(-1, 4)
    r = transform_boxes(b, H)
    if not len(b):
        return r
    h_inv = np.linalg.inv(np.asarray(H, dtype=np.float64))
    start = r.copy()
    res = transform_boxes(r, h_inv) - b
    todo = np.abs(res).max(axis=1) > tol
    eps = 1e-4 * max(float(np.abs(r).max()), 1.0)
    for _ in range(iterations):
        if not todo.any():
            break
        rt, ft, bt = r[todo], res[todo], b[todo]
        jac = np.empty((len(rt), 4, 4))
        for j in range(4):
            d = rt.copy()
            d[:, j] += eps
            jac[:, :, j] = (transform_boxes(d, h_inv) - bt - ft) / eps
        ok = np.abs(np.linalg.det(jac)) > 1e-12
        step = np.zeros_like(rt)
        if ok.any():
            step[ok] = np.linalg.solve(jac[ok], ft[ok][..., None])[..., 0]
        idx = np.flatnonzero(todo)
        r[idx] = rt - step
        res[idx] = transform_boxes(r[idx], h_inv) - bt
        todo[idx[~ok]] = False
        todo[idx] &= np.abs(res[idx]).max(axis=1) > tol
    bad = (np.abs(res).max(axis=1) > 0.5) | (r[:, 2] <= r[:, 0]) | (r[:, 3] <= r[:, 1])
    r[bad] = start[bad]
    return r


def front_to_image(front_boxes: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Front-frame boxes -> (quads (K, 4, 2), axis-aligned boxes (K, 4)) in image pixels."""
    Hinv = np.linalg.inv(H)
    quads = transform_points(box_corners(front_boxes), Hinv)
    if len(quads) == 0:
        return np.zeros((0, 4, 2)), np.zeros((0, 4))
    return quads, np.concatenate([quads.min(axis=1), quads.max(axis=1)], axis=1)


def quad_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two convex quads ((4, 2) each, any orientation)."""
    pa = np.asarray(a, dtype=np.float32).reshape(-1, 2)
    pb = np.asarray(b, dtype=np.float32).reshape(-1, 2)
    area_a = abs(float(cv2.contourArea(pa)))
    area_b = abs(float(cv2.contourArea(pb)))
    inter, _ = cv2.intersectConvexConvex(pa, pb)
    union = area_a + area_b - float(inter)
    return float(inter) / union if union > 0 else 0.0
