"""Ray casting of axis-aligned planar surfaces through a pinhole camera, vectorised in numpy.

The camera sits at the world origin (x right, y down, z forward). Every surface is a
rectangle (or disk) in a world plane x = c, y = c or z = c; each surface is cast only inside
the image window its corners project to, which keeps the cost near one pass over the image.
Looking straight along +z (``Camera.rot`` None), a pixel's ray meets such a plane at a depth
that is a function of one image axis only, and rays are separable; a turned camera
(``Camera.rot``) casts each pixel's own ray, and the depth it reports is the hit's z along
that camera's optical axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from furniseg.data.materials import Material, albedo

# In-plane axes (s, t) of each plane orientation: z-plane -> (x, y), x-plane -> (z, y), y-plane -> (x, z).
_INPLANE = {2: (0, 1), 0: (2, 1), 1: (0, 2)}


@dataclass
class Quad:
    axis: int  # the plane's normal axis (0 = x, 1 = y, 2 = z)
    c: float  # the plane's coordinate on that axis
    a: tuple[float, float]  # extent along the first in-plane axis
    b: tuple[float, float]  # extent along the second in-plane axis
    mat: int
    shade: float = 1.0
    disk: bool = False
    holes: list[tuple[float, float, float, float]] = field(default_factory=list)  # (a0, a1, b0, b1)
    recess: int = -1  # index of the open compartment whose opening lets light in
    receiver: bool = False  # wall/floor: receives the furniture's cast shadow
    grain_t: bool = True
    missing: float = 0.0  # extra chance of no depth reading (glass, very dark surfaces)
    # boxes (x0, x1, y0, y1, z0, z1) that cast a soft shadow on it: a handle, a moulding
    casters: list[tuple[float, float, float, float, float, float]] = field(default_factory=list)


@dataclass
class Camera:
    f: float
    width: int
    height: int
    # camera-from-world rotation (3, 3); None: looking along the world +z axis, unturned
    rot: np.ndarray | None = None

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.height / 2.0

    def project(self, x: float, y: float, z: float) -> tuple[float, float]:
        """Image pixel of the world point (x, y, z)."""
        if self.rot is not None:
            x, y, z = (float(v) for v in self.rot @ np.array([x, y, z]))
        return self.f * x / z + self.cx, self.f * y / z + self.cy

    def to_camera(self, P: np.ndarray) -> np.ndarray:
        """World points (..., 3) in this camera's frame (metres)."""
        P = np.asarray(P, dtype=np.float64)
        return P if self.rot is None else P @ self.rot.T

    def project_points(self, P: np.ndarray) -> np.ndarray:
        """Image pixels (..., 2) of world points (..., 3) in front of the camera."""
        C = self.to_camera(P)
        return np.stack(
            [self.f * C[..., 0] / C[..., 2] + self.cx, self.f * C[..., 1] / C[..., 2] + self.cy],
            axis=-1,
        )


def view_rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Camera-from-world rotation of a camera turned by ``yaw_deg`` about the vertical axis
    (positive: towards +x, to its right) and then by ``pitch_deg`` about its own x axis
    (positive: looking down, towards +y); its x axis stays horizontal (no roll)."""
    a, b = np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)
    ry = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), np.sin(b)], [0.0, -np.sin(b), np.cos(b)]])
    return (ry @ rx).T  # world-from-camera is ry @ rx


@dataclass
class Light:
    direction: np.ndarray  # unit vector the light travels along
    ambient: float
    diffuse: float
    color: np.ndarray  # (3,)


@dataclass
class Recess:
    """An open compartment: light reaches its inside only through the opening."""

    x0: float
    x1: float
    y0: float
    y1: float
    z_open: float
    z_back: float
    occlusion: float = 0.4  # how much darker its back is than its opening (ambient light)


def add_box(
    quads: list[Quad],
    x0: float,
    x1: float,
    y0: float,
    y1: float,
    z0: float,
    z1: float,
    mat: int,
    **kw,
) -> None:
    """The five faces of a box a camera in front of it can see (front, top, bottom, sides)."""
    quads.append(Quad(2, z0, (x0, x1), (y0, y1), mat, **kw))
    if z1 - z0 > 1e-4:
        quads.append(Quad(0, x0, (z0, z1), (y0, y1), mat, **kw))
        quads.append(Quad(0, x1, (z0, z1), (y0, y1), mat, **kw))
        quads.append(Quad(1, y0, (x0, x1), (z0, z1), mat, **kw))
        quads.append(Quad(1, y1, (x0, x1), (z0, z1), mat, **kw))


def _window(q: Quad, cam: Camera) -> tuple[int, int, int, int] | None:
    pts = []
    ia, ib = _INPLANE[q.axis]
    for a in q.a:
        for b in q.b:
            p = [0.0, 0.0, 0.0]
            p[q.axis], p[ia], p[ib] = q.c, a, b
            pts.append(p)
    P = np.asarray(pts)
    z = np.maximum(P[:, 2], 0.05)
    u = cam.f * P[:, 0] / z + cam.cx
    v = cam.f * P[:, 1] / z + cam.cy
    j0, j1 = int(np.floor(u.min())) - 1, int(np.ceil(u.max())) + 1
    i0, i1 = int(np.floor(v.min())) - 1, int(np.ceil(v.max())) + 1
    j0, j1 = max(j0, 0), min(j1, cam.width)
    i0, i1 = max(i0, 0), min(i1, cam.height)
    if j0 >= j1 or i0 >= i1:
        return None
    return i0, i1, j0, j1


def _in(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (v >= lo) & (v < hi)


def _hit(q: Quad, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth (broadcast to the window) and inside-mask of the ray hits on ``q``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if q.axis == 2:
            X, Y = dx[None, :] * q.c, dy[:, None] * q.c
            inside = _in(X, *q.a) & _in(Y, *q.b)
            if q.disk:
                ca, ra = (q.a[0] + q.a[1]) / 2, (q.a[1] - q.a[0]) / 2
                cb, rb = (q.b[0] + q.b[1]) / 2, (q.b[1] - q.b[0]) / 2
                inside &= ((X - ca) / ra) ** 2 + ((Y - cb) / rb) ** 2 <= 1.0
            for h0, h1, g0, g1 in q.holes:
                inside &= ~(_in(X, h0, h1) & _in(Y, g0, g1))
            z = np.float64(q.c)  # a scalar: the whole window is at one depth
        elif q.axis == 0:
            zc = q.c / dx
            ok = np.isfinite(zc) & (zc > 0)
            zc = np.where(ok, zc, np.inf)
            Y = dy[:, None] * zc[None, :]
            inside = (ok & _in(zc, *q.a))[None, :] & _in(Y, *q.b)
            z = np.broadcast_to(zc[None, :], inside.shape)
        else:
            zr = q.c / dy
            ok = np.isfinite(zr) & (zr > 0)
            zr = np.where(ok, zr, np.inf)
            X = dx[None, :] * zr[:, None]
            inside = (ok & _in(zr, *q.b))[:, None] & _in(X, *q.a)
            z = np.broadcast_to(zr[:, None], inside.shape)
    return z, inside


def _recess_light(rec: Recess, L: np.ndarray, X: np.ndarray, Y: np.ndarray, Z: np.ndarray) -> tuple:
    """Soft shadow (the opening's rim blocks the light) and an ambient-occlusion factor."""
    s = (Z - rec.z_open) / max(L[2], 1e-3)
    qx, qy = X - s * L[0], Y - s * L[1]
    inside = np.minimum.reduce([qx - rec.x0, rec.x1 - qx, qy - rec.y0, rec.y1 - qy])
    soft = 0.003 + 0.05 * np.maximum(Z - rec.z_open, 0.0)
    lit = np.clip(inside / soft + 0.5, 0.0, 1.0)
    depth_frac = np.clip((Z - rec.z_open) / max(rec.z_back - rec.z_open, 1e-3), 0.0, 1.0)
    return lit, 1.0 - rec.occlusion * depth_frac


def _box_shadow(
    box: tuple, L: np.ndarray, X: np.ndarray, Y: np.ndarray, Z: np.ndarray
) -> np.ndarray:
    """1 where the segment from the point towards the light misses the furniture box, else 0."""
    t_in = np.zeros_like(X)
    t_out = np.full_like(X, np.inf)
    for P, lo, hi, d in (
        (X, box[0], box[1], -L[0]),
        (Y, box[2], box[3], -L[1]),
        (Z, box[4], box[5], -L[2]),
    ):
        if abs(d) < 1e-9:
            outside = (P < lo) | (P > hi)
            t_out = np.where(outside, -np.inf, t_out)
            continue
        ta, tb = (lo - P) / d, (hi - P) / d
        t_in = np.maximum(t_in, np.minimum(ta, tb))
        t_out = np.minimum(t_out, np.maximum(ta, tb))
    return (t_in > t_out).astype(np.float32)


def _soft_shadow(
    boxes: list[tuple], L: np.ndarray, X: np.ndarray, Y: np.ndarray, Z: np.ndarray
) -> np.ndarray:
    """The share of a small area light (four directions around ``L``) that no box hides:
    a cast shadow with a penumbra growing with the distance to the caster."""
    out = np.zeros_like(X, dtype=np.float32)
    for ox, oy in ((0.06, 0.06), (-0.06, 0.06), (0.06, -0.06), (-0.06, -0.06)):
        d = np.array([L[0] + ox, L[1] + oy, L[2]])
        d = d / np.linalg.norm(d)
        free = np.ones_like(out)
        for box in boxes:
            free *= _box_shadow(box, d, X, Y, Z)
        out += 0.25 * free
    return out


def _shade(
    q: Quad,
    mats: list[Material],
    light: Light,
    recesses: list[Recess],
    occluder: tuple | None,
    X: np.ndarray,
    Y: np.ndarray,
    Z: np.ndarray,
) -> np.ndarray:
    """Linear RGB (N, 3) of ``q`` at the world points (X, Y, Z) on it, lit by ``light``."""
    L = light.direction
    coords = {0: X, 1: Y, 2: Z}
    ia, ib = _INPLANE[q.axis]
    col = albedo(mats[q.mat], coords[ia], coords[ib], q.grain_t)
    # the side facing the camera, which sits at the origin
    sign = -1.0 if q.axis == 2 else -np.sign(q.c)
    ndotl = max(0.0, -sign * float(L[q.axis]))
    lit = np.ones_like(Z)
    ao = 1.0
    if q.recess >= 0:
        lit, ao = _recess_light(recesses[q.recess], L, X, Y, Z)
    if q.receiver and occluder is not None:
        lit = lit * (0.35 + 0.65 * _box_shadow(occluder, L, X, Y, Z))
    if q.casters:
        lit = lit * _soft_shadow(q.casters, L, X, Y, Z)
    shading = (light.ambient * ao + light.diffuse * ndotl * lit) * q.shade
    spec = mats[q.mat].shininess * ndotl**8 * lit
    return col * shading[:, None] * light.color[None, :] + spec[:, None]


def render(
    quads: list[Quad],
    mats: list[Material],
    cam: Camera,
    light: Light,
    recesses: list[Recess],
    occluder: tuple | None,
) -> dict[str, np.ndarray]:
    """Linear RGB (H, W, 3) in [0, ~1], depth z (metres, along the camera's optical axis),
    cos of the incidence angle, and a per-pixel extra missing-reading probability."""
    if cam.rot is not None:
        return _render_turned(quads, mats, cam, light, recesses, occluder)
    H, W = cam.height, cam.width
    zbuf = np.full((H, W), np.inf)
    rgb = np.zeros((H, W, 3), np.float32)
    cosb = np.ones((H, W), np.float32)
    miss = np.zeros((H, W), np.float32)
    ju = (np.arange(W) + 0.5 - cam.cx) / cam.f
    iv = (np.arange(H) + 0.5 - cam.cy) / cam.f
    for q in quads:
        win = _window(q, cam)
        if win is None:
            continue
        i0, i1, j0, j1 = win
        dx, dy = ju[j0:j1], iv[i0:i1]
        z, inside = _hit(q, dx, dy)
        zw = zbuf[i0:i1, j0:j1]
        m = inside & (z < zw)
        if not m.any():
            continue
        ii, jj = np.nonzero(m)
        zm = np.full(ii.shape, z) if np.ndim(z) == 0 else z[ii, jj]
        X, Y = dx[jj] * zm, dy[ii] * zm
        col = _shade(q, mats, light, recesses, occluder, X, Y, zm)
        norm = np.sqrt(dx[jj] ** 2 + dy[ii] ** 2 + 1.0)
        cos_t = {2: 1.0 / norm, 0: np.abs(dx[jj]) / norm, 1: np.abs(dy[ii]) / norm}[q.axis]
        zw[m] = zm
        rgb[i0:i1, j0:j1][m] = col
        cosb[i0:i1, j0:j1][m] = cos_t
        miss[i0:i1, j0:j1][m] = q.missing
    zbuf[~np.isfinite(zbuf)] = 0.0
    return {"rgb": rgb, "depth": zbuf.astype(np.float32), "cos": cosb, "missing": miss}


_NEAR = 0.02  # metres: the part of a surface closer to the camera plane is not cast


def _corners(q: Quad) -> np.ndarray:
    """The four world corners (4, 3) of ``q``'s rectangle, in order around it."""
    ia, ib = _INPLANE[q.axis]
    P = np.empty((4, 3))
    P[:, q.axis] = q.c
    P[:, ia] = (q.a[0], q.a[1], q.a[1], q.a[0])
    P[:, ib] = (q.b[0], q.b[0], q.b[1], q.b[1])
    return P


def _window_turned(q: Quad, cam: Camera) -> tuple[int, int, int, int] | None:
    """The pixel window of ``q`` seen by a turned camera: its rectangle in the camera frame,
    clipped to the part in front of the camera, projected, bounded."""
    assert cam.rot is not None
    C = _corners(q) @ cam.rot.T
    z = C[:, 2]
    if (z < _NEAR).any():
        if (z < _NEAR).all():
            return None
        pts = []
        for k in range(4):  # Sutherland-Hodgman against the plane z = _NEAR
            p, n = C[k], C[(k + 1) % 4]
            if p[2] >= _NEAR:
                pts.append(p)
            if (p[2] >= _NEAR) != (n[2] >= _NEAR):
                pts.append(p + (n - p) * (_NEAR - p[2]) / (n[2] - p[2]))
        C = np.asarray(pts)
    u = cam.f * C[:, 0] / C[:, 2] + cam.cx
    v = cam.f * C[:, 1] / C[:, 2] + cam.cy
    j0 = max(int(np.floor(max(u.min(), -1.0))) - 1, 0)
    j1 = min(int(np.ceil(min(u.max(), cam.width + 1.0))) + 1, cam.width)
    i0 = max(int(np.floor(max(v.min(), -1.0))) - 1, 0)
    i1 = min(int(np.ceil(min(v.max(), cam.height + 1.0))) + 1, cam.height)
    if j0 >= j1 or i0 >= i1:
        return None
    return i0, i1, j0, j1


def _render_turned(
    quads: list[Quad],
    mats: list[Material],
    cam: Camera,
    light: Light,
    recesses: list[Recess],
    occluder: tuple | None,
) -> dict[str, np.ndarray]:
    """``render`` for a camera turned by ``cam.rot``: each pixel's ray in the world frame is
    ``rot.T @ (u, v, 1)``, its hit at ray parameter t is the point's depth along the
    optical axis (the ray's camera-frame z is 1)."""
    assert cam.rot is not None
    H, W = cam.height, cam.width
    zbuf = np.full((H, W), np.inf)
    rgb = np.zeros((H, W, 3), np.float32)
    cosb = np.ones((H, W), np.float32)
    miss = np.zeros((H, W), np.float32)
    ju = (np.arange(W) + 0.5 - cam.cx) / cam.f
    iv = (np.arange(H) + 0.5 - cam.cy) / cam.f
    R = cam.rot  # world direction k of a ray: R[0, k] u + R[1, k] v + R[2, k]
    D = [R[0, k] * ju[None, :] + R[1, k] * iv[:, None] + R[2, k] for k in range(3)]
    norm = np.sqrt(ju[None, :] ** 2 + iv[:, None] ** 2 + 1.0)
    for q in quads:
        win = _window_turned(q, cam)
        if win is None:
            continue
        i0, i1, j0, j1 = win
        d = [Dk[i0:i1, j0:j1] for Dk in D]
        ia, ib = _INPLANE[q.axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = q.c / d[q.axis]
            zw = zbuf[i0:i1, j0:j1]
            m = (t > 0) & (t < zw)  # inf never passes: zw <= inf
            A, B = t * d[ia], t * d[ib]
        m &= _in(A, *q.a) & _in(B, *q.b)
        if q.disk:
            ca, ra = (q.a[0] + q.a[1]) / 2, (q.a[1] - q.a[0]) / 2
            cb, rb = (q.b[0] + q.b[1]) / 2, (q.b[1] - q.b[0]) / 2
            m &= ((A - ca) / ra) ** 2 + ((B - cb) / rb) ** 2 <= 1.0
        for h0, h1, g0, g1 in q.holes:  # z-planes only: (x0, x1, y0, y1)
            m &= ~(_in(A, h0, h1) & _in(B, g0, g1))
        if not m.any():
            continue
        tm = t[m]
        P = [np.full(tm.shape, float(q.c)), A[m], B[m]]
        X, Y, Z = (P[[q.axis, ia, ib].index(k)] for k in range(3))
        col = _shade(q, mats, light, recesses, occluder, X, Y, Z)
        zw[m] = tm
        rgb[i0:i1, j0:j1][m] = col
        cosb[i0:i1, j0:j1][m] = np.abs(d[q.axis][m]) / norm[i0:i1, j0:j1][m]
        miss[i0:i1, j0:j1][m] = q.missing
    zbuf[~np.isfinite(zbuf)] = 0.0
    return {"rgb": rgb, "depth": zbuf.astype(np.float32), "cos": cosb, "missing": miss}
