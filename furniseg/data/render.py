"""Ray casting of axis-aligned planar surfaces through a pinhole camera, vectorised in numpy.

The camera sits at the origin looking along +z (x right, y down). Every surface is a
rectangle (or disk) in a plane x = c, y = c or z = c, so a pixel's ray meets it at a depth
that is a function of one image axis only; each surface is cast only inside the image
window its corners project to, which keeps the cost near one pass over the image.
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

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.height / 2.0

    def project(self, x: float, y: float, z: float) -> tuple[float, float]:
        return self.f * x / z + self.cx, self.f * y / z + self.cy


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


def render(
    quads: list[Quad],
    mats: list[Material],
    cam: Camera,
    light: Light,
    recesses: list[Recess],
    occluder: tuple | None,
) -> dict[str, np.ndarray]:
    """Linear RGB (H, W, 3) in [0, ~1], depth z (metres), cos of the incidence angle, and a
    per-pixel extra missing-reading probability."""
    H, W = cam.height, cam.width
    zbuf = np.full((H, W), np.inf)
    rgb = np.zeros((H, W, 3), np.float32)
    cosb = np.ones((H, W), np.float32)
    miss = np.zeros((H, W), np.float32)
    ju = (np.arange(W) + 0.5 - cam.cx) / cam.f
    iv = (np.arange(H) + 0.5 - cam.cy) / cam.f
    L = light.direction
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
        coords = {0: X, 1: Y, 2: zm}
        ia, ib = _INPLANE[q.axis]
        col = albedo(mats[q.mat], coords[ia], coords[ib], q.grain_t)
        sign = -1.0 if q.axis == 2 else -np.sign(q.c)
        ndotl = max(0.0, -sign * float(L[q.axis]))
        lit = np.ones_like(zm)
        ao = 1.0
        if q.recess >= 0:
            lit, ao = _recess_light(recesses[q.recess], L, X, Y, zm)
        if q.receiver and occluder is not None:
            lit = lit * (0.35 + 0.65 * _box_shadow(occluder, L, X, Y, zm))
        if q.casters:
            lit = lit * _soft_shadow(q.casters, L, X, Y, zm)
        shading = (light.ambient * ao + light.diffuse * ndotl * lit) * q.shade
        spec = mats[q.mat].shininess * ndotl**8 * lit
        col = col * shading[:, None] * light.color[None, :] + spec[:, None]
        norm = np.sqrt(dx[jj] ** 2 + dy[ii] ** 2 + 1.0)
        cos_t = {2: 1.0 / norm, 0: np.abs(dx[jj]) / norm, 1: np.abs(dy[ii]) / norm}[q.axis]
        zw[m] = zm
        rgb[i0:i1, j0:j1][m] = col
        cosb[i0:i1, j0:j1][m] = cos_t
        miss[i0:i1, j0:j1][m] = q.missing
    zbuf[~np.isfinite(zbuf)] = 0.0
    return {"rgb": rgb, "depth": zbuf.astype(np.float32), "cos": cosb, "missing": miss}
