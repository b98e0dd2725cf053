"""Where the elements are in metres: the front plane, each element's corners and its joint in
the camera frame.

The camera frame is OpenCV's: x to the right, y down, z forward along the optical axis, in
metres. A pixel (u, v) at depth z back-projects to ((u - cx) z / fx, (v - cy) z / fy, z).

* :func:`fit_plane` fits the front's plane to the depth readings inside the front's quad,
  robustly (recessed shelves, handles and missing readings do not tilt it).
* :func:`element_corners` intersects the rays of a box's four image corners with that
  plane: the element's corners in metres, as a robot would touch them on the front face.
* :func:`joint` gives the element's joint: for a door (``revolute``) the hinge axis, a line
  along the side the hinge is on, pointing so that a positive angle swings the free edge
  towards the camera (the door opens outward); for a drawer (``prismatic``) the slide
  direction, the plane's normal towards the camera.

Without depth the same quantities are given in the units of a plane one unit in front of
the camera, facing it (``Plane.metric`` is False): the layout is right, the scale unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from furniseg.core.errors import InputError
from furniseg.core.geometry import box_corners
from furniseg.core.types import HINGES
from furniseg.ops.depth import inlier_counts

#: intrinsics assumed when an image carries none: a Kinect-like 525 px focal length at
#: 640 px width, scaled with the image, principal point at the centre
DEFAULT_FOCAL_AT_640 = 525.0


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def default(cls, width: int, height: int) -> Intrinsics:
        f = DEFAULT_FOCAL_AT_640 * width / 640.0
        return cls(f, f, width / 2.0, height / 2.0)

    @classmethod
    def of(cls, meta: dict | None, width: int, height: int) -> Intrinsics:
        """An image's ``intrinsics`` ``{fx, fy, cx, cy}`` (the dataset layout), else the
        default for its size."""
        k = (meta or {}).get("intrinsics")
        if not k:
            return cls.default(width, height)
        try:
            out = cls(float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"]))
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"intrinsics: needs numbers fx, fy, cx, cy (got {k!r})") from e
        if not (out.fx > 0 and out.fy > 0):
            raise InputError(f"intrinsics: fx and fy must be > 0 (got {k!r})")
        return out

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """(N, 3) viewing rays (z = 1) of (N, 2) pixels."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return np.c_[
            (uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy, np.ones(len(uv))
        ]


@dataclass(frozen=True)
class Plane:
    """The plane n . X = d (n a unit normal pointing towards the camera, so n_z < 0 and
    d < 0 for a plane in front of it); ``metric`` False when it was not fitted to depth."""

    normal: np.ndarray  # (3,)
    d: float
    metric: bool = True
    inliers: float = 1.0  # share of the readings used within the inlier band

    @property
    def distance(self) -> float:
        """Distance from the camera to the plane (metres when metric)."""
        return float(-self.d)

    def intersect(self, rays: np.ndarray) -> np.ndarray:
        """(N, 3) points where (N, 3) rays from the camera meet the plane."""
        rays = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
        denom = rays @ self.normal
        if np.any(np.abs(denom) < 1e-9):
            raise InputError("a ray runs parallel to the front plane")
        return rays * (self.d / denom)[:, None]


def plane_of(corners: np.ndarray) -> Plane:
    """The plane through an element's (4, 3) corners (TL, TR, BR, BL), normal to the camera."""
    c = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    n = np.cross(c[1] - c[0], c[3] - c[0]) + np.cross(c[3] - c[2], c[1] - c[2])
    n /= np.linalg.norm(n)
    if n[2] > 0:
        n = -n
    return Plane(n, float(n @ c.mean(axis=0)))


def unit_plane() -> Plane:
    """The plane one unit in front of the camera, facing it (the non-metric stand-in)."""
    return Plane(np.array([0.0, 0.0, -1.0]), -1.0, metric=False)


def _inside(quad: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(quad).astype(np.int32).reshape(-1, 1, 2)], 1)
    return mask.astype(bool)


def fit_plane(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    quad: np.ndarray | None = None,
    max_points: int = 20000,
    band_m: float = 0.01,
    seed: int = 0,
) -> Plane:
    """The front's plane from a depth map in metres (0 or non-finite: no reading), read
    inside ``quad`` ((4, 2) image corners; None: the whole image).

    RANSAC on up to ``max_points`` back-projected readings proposes the plane most readings
    lie within ``band_m`` of (the front face, not the shelves behind it or the handles in
    front), then a least-squares refit on those inliers settles it. Fewer than 50 readings
    raise InputError."""
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    if quad is not None:
        valid &= _inside(np.asarray(quad, dtype=np.float64), d.shape)
    idx = np.flatnonzero(valid.ravel())
    if idx.size < 50:
        raise InputError(f"front plane: {idx.size} depth readings inside the front, needs 50")
    rng = np.random.default_rng(seed)
    if idx.size > max_points:
        idx = rng.choice(idx, max_points, replace=False)
    v, u = np.divmod(idx, d.shape[1])
    z = d.ravel()[idx]
    pts = intrinsics.rays(np.c_[u, v]) * z[:, None]
    # 200 hypotheses at once, each counted on a few thousand readings (as good a vote,
    # far cheaper); the refit below uses them all
    sub = pts[rng.choice(len(pts), min(len(pts), 3000), replace=False)]
    tri = sub[rng.integers(0, len(sub), size=(200, 3))]  # 200 hypotheses at once
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    ok = norms > 1e-12
    if not ok.any():
        raise InputError("front plane: the depth readings are collinear")
    normals = normals[ok] / norms[ok, None]
    offsets = np.einsum("ij,ij->i", normals, tri[ok, 0])
    counts = inlier_counts(sub, normals, offsets, np.full(len(sub), band_m))
    k = int(np.argmax(counts))
    n, off = normals[k], float(offsets[k])
    keep = np.abs(pts @ n - off) < band_m
    n, off = refit_plane(pts[keep])
    return Plane(n, off, metric=True, inliers=float(keep.mean()))


def refit_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The least-squares plane n . X = off through (N, 3) points, n a unit normal towards
    the camera (n_z <= 0)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    n = vt[-1]
    if n[2] > 0:
        n = -n
    return n, float(n @ centre)


def element_corners(box_or_quad: np.ndarray, plane: Plane, intrinsics: Intrinsics) -> np.ndarray:
    """(4, 3) corners on the plane of an image box ``(x0, y0, x1, y1)`` or quad ((4, 2):
    the front's box mapped back into a photo at an angle): top-left, top-right,
    bottom-right, bottom-left as seen from the front."""
    a = np.asarray(box_or_quad, dtype=np.float64)
    uv = a if a.shape == (4, 2) else box_corners(a)[0]
    return plane.intersect(intrinsics.rays(uv))


@dataclass(frozen=True)
class Joint:
    """An element's joint in the camera frame: ``revolute`` (a hinge axis through
    ``origin`` along ``axis``), ``prismatic`` (sliding along ``axis`` from ``origin``, the
    element's centre) or ``none`` (a shelf)."""

    kind: str
    origin: np.ndarray  # (3,)
    axis: np.ndarray  # (3,) unit


def joint(corners: np.ndarray, motion: str, plane: Plane, hinge: str | None = None) -> Joint:
    """The joint of an element with ``corners`` (:func:`element_corners`)."""
    tl, tr, br, bl = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    n = plane.normal / np.linalg.norm(plane.normal)
    if motion == "prismatic":
        return Joint("prismatic", (tl + tr + br + bl) / 4.0, n)
    if motion == "none":
        return Joint("none", (tl + tr + br + bl) / 4.0, n)
    if motion != "revolute":
        raise ValueError(f"motion {motion!r}: one of revolute, prismatic, none")
    edges = {  # the hinge side's two ends, and the opposite (free) side's midpoint
        "left": (tl, bl, (tr + br) / 2),
        "right": (tr, br, (tl + bl) / 2),
        "top": (tl, tr, (bl + br) / 2),
        "bottom": (bl, br, (tl + tr) / 2),
    }
    if hinge not in edges:
        raise ValueError(f"hinge {hinge!r}: one of {', '.join(HINGES)}")
    a, b, free = edges[hinge]
    origin = (a + b) / 2.0
    axis = (b - a) / np.linalg.norm(b - a)
    # a positive angle moves the free edge along axis x (free - origin): towards the camera
    if np.cross(axis, free - origin) @ n < 0:
        axis = -axis
    return Joint("revolute", origin, axis)


@dataclass
class FrontGeometry:
    """The 3D description of one image's elements (camera frame; metres when
    ``plane.metric``): per element its corners, its handles' centres and its joint (None
    for a door whose hinge side is unknown)."""

    plane: Plane
    intrinsics: Intrinsics
    corners: list[np.ndarray]  # (4, 3) each
    handle_centres: list[np.ndarray]  # (k, 3) each
    joints: list[Joint | None]
    note: str = ""  # why the plane is not metric, when depth was asked for


def _handle_centre(
    box: np.ndarray, plane: Plane, k: Intrinsics, depth: np.ndarray | None
) -> np.ndarray:
    """A handle's grasp point: the median depth reading in the middle of its box when there
    is one near the front (a bar stands proud of it), else its centre on the plane."""
    x0, y0, x1, y1 = np.asarray(box, dtype=np.float64)
    centre = np.array([[(x0 + x1) / 2, (y0 + y1) / 2]])
    on_plane = plane.intersect(k.rays(centre))[0]
    if depth is None or not plane.metric:
        return on_plane
    h, w = depth.shape
    cx, cy, rx, ry = centre[0, 0], centre[0, 1], max((x1 - x0) / 4, 1), max((y1 - y0) / 4, 1)
    a, b = int(np.clip(cy - ry, 0, h - 1)), int(np.clip(cy + ry + 1, 1, h))
    c, d = int(np.clip(cx - rx, 0, w - 1)), int(np.clip(cx + rx + 1, 1, w))
    z = depth[a:b, c:d]
    z = z[np.isfinite(z) & (z > 0)]
    if not z.size:
        return on_plane
    zm = float(np.median(z))
    if abs(zm - on_plane[2]) > 0.1:  # a reading past the front (a hole, a shelf) is no handle
        return on_plane
    return k.rays(centre)[0] * zm


def describe(
    elements_quads: np.ndarray,
    motions: list[str],
    hinges: list[str],
    handles: list[np.ndarray],
    intrinsics: Intrinsics,
    depth: np.ndarray | None = None,
    front_quad: np.ndarray | None = None,
) -> FrontGeometry:
    """Elements in 3D: the front plane fitted to ``depth`` inside ``front_quad`` (the unit
    plane without depth, or when too few readings are there: then ``note`` says why), each
    element's corners from its image quad, its handles' centres and its joint."""
    plane, note = unit_plane(), ""
    if depth is not None:
        try:
            plane = fit_plane(depth, intrinsics, front_quad)
        except InputError as e:
            note = str(e)
    quads = np.asarray(elements_quads, dtype=np.float64).reshape(-1, 4, 2)
    hinges = list(hinges) or [""] * len(quads)  # no articulation stage: no hinge sides
    handles = list(handles) or [np.zeros((0, 4))] * len(quads)
    corners = [element_corners(q, plane, intrinsics) for q in quads]
    centres = [
        np.array(
            [_handle_centre(b, plane, intrinsics, depth) for b in np.reshape(h, (-1, 4))]
        ).reshape(-1, 3)
        for h in handles
    ]
    joints: list[Joint | None] = []
    for c, m, h in zip(corners, motions, hinges, strict=True):
        joints.append(None if m == "revolute" and not h else joint(c, m, plane, h or None))
    return FrontGeometry(plane, intrinsics, corners, centres, joints, note)
