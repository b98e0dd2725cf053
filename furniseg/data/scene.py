"""A layout placed in front of the camera as 3D surfaces with materials, plus its ground
truth (boxes in image pixels and the front face) computed from the same geometry.

The scene's world frame has the camera at its origin, x right, y down (the floor at
y = the camera's height) and the furniture's front facing -z; a head-on camera looks along
+z, so world and camera frame coincide; an angled view turns the camera (``Camera.rot``)
and places the piece where it looks."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from furniseg.data.materials import WOODS, Material, finish_material, make_material
from furniseg.data.parts import Cell, Layout
from furniseg.data.render import Camera, Light, Quad, Recess, add_box, view_rotation
from furniseg.data.styles import Mix

LABEL_INDEX = {"door": 0, "drawer": 1, "shelf": 2}
MOTION = {"door": "revolute", "drawer": "prismatic", "shelf": "none"}
HINGE = {"L": "left", "R": "right", "T": "top", "B": "bottom"}
WALL, FLOOR, CARCASS, FRONT, FRONT2, INTERIOR, CAVITY, METAL, GLASS, OBJ0 = range(10)
N_OBJECT_MATS = 6


@dataclass
class Scene:
    quads: list[Quad]
    mats: list[Material]
    cam: Camera
    light: Light
    recesses: list[Recess]
    occluder: tuple
    boxes: np.ndarray  # (n, 4) image pixels
    labels: np.ndarray
    front_quad: np.ndarray  # (4, 2) TL TR BR BL
    distance: float  # camera to the front plane (world z), metres
    attrs: list[dict] = field(default_factory=list)  # per box: handles, motion, hinge
    # yaw_deg, pitch_deg (0 head-on) and height_m, the camera's height above the floor
    view: dict = field(default_factory=dict)
    # the front face's corners TL TR BR BL (4, 3) in the world frame, metres
    front_corners: np.ndarray = field(default_factory=lambda: np.zeros((4, 3)))


@dataclass(frozen=True)
class ViewRange:
    """The angled views to draw from: yaw and pitch up to these (degrees, either sign), the
    camera's height above the floor in [height_min, height_max] (metres)."""

    yaw_max: float = 35.0
    pitch_max: float = 35.0
    height_min: float = 0.5
    height_max: float = 1.8


def _muted(rng: np.random.Generator, lo: float, hi: float, saturation: float) -> tuple:
    """A room colour: mostly grey/beige, a little saturation."""
    grey = rng.uniform(lo, hi)
    return tuple(np.clip(grey * (1.0 + saturation * rng.uniform(-1, 1, 3)), 0.02, 1.0))


def _materials(rng: np.random.Generator) -> list[Material]:
    front = finish_material(rng)
    carcass = front if rng.random() < 0.55 else finish_material(rng)
    front2 = front if rng.random() < 0.8 else finish_material(rng)
    interior = carcass if rng.random() < 0.6 else make_material("plain", rng)
    wall = make_material("wall", rng, _muted(rng, 0.5, 0.95, 0.15))
    floor_kind = str(rng.choice(["floor_wood", "floor_tile", "carpet"], p=[0.5, 0.3, 0.2]))
    if floor_kind == "floor_wood":
        floor = make_material(floor_kind, rng, WOODS[int(rng.integers(len(WOODS)))])
    else:
        floor = make_material(floor_kind, rng, _muted(rng, 0.25, 0.85, 0.25))
    cavity = make_material("dark", rng, tuple(np.full(3, rng.uniform(0.04, 0.15))))
    metal = make_material("metal", rng)
    glass = make_material("glass", rng, tuple(rng.uniform(0.15, 0.45, 3)))
    objs = [
        make_material(str(rng.choice(["paint", "plain", "wood"])), rng)
        for _ in range(N_OBJECT_MATS)
    ]
    return [wall, floor, carcass, front, front2, interior, cavity, metal, glass, *objs]


def _place_camera(layout: Layout, cam: Camera, rng: np.random.Generator, dmin: float, dmax: float):
    """Distance and offset so that the furniture fills 45-90% of the frame, off-centre."""
    htot = layout.H + layout.base_h
    size = max(layout.W / cam.width, htot / cam.height)  # metres per pixel at f = 1
    if rng.random() < 0.3:  # distance first, then keep the furniture between 30% and 95% fill
        z = float(np.clip(rng.uniform(dmin, dmax), cam.f * size / 0.95, cam.f * size / 0.3))
    else:
        z = cam.f * size / rng.uniform(0.45, 0.9)
    z = float(np.clip(z, dmin, dmax))
    z = max(z, cam.f * max(layout.W / (0.95 * cam.width), htot / (0.95 * cam.height)))
    w_px, h_px = cam.f * layout.W / z, cam.f * htot / z
    margin = 6.0
    u_left = rng.uniform(margin, max(margin, cam.width - margin - w_px))
    # the camera stands 0.3-2 m above the floor (a tripod or a hand), never below it
    lo = max(margin, cam.cy + cam.f * (0.3 - htot) / z)
    hi = min(cam.height - margin - h_px, cam.cy + cam.f * (2.0 - htot) / z)
    v_top = rng.uniform(lo, hi) if hi > lo else min(lo, cam.height - margin - h_px)
    return z, (u_left - cam.cx) * z / cam.f, (v_top - cam.cy) * z / cam.f


def _place_view(
    layout: Layout,
    cam: Camera,
    rng: np.random.Generator,
    dmin: float,
    dmax: float,
    view: ViewRange,
) -> tuple[float, float, float, float, float] | None:
    """An angled view of the piece: yaw and pitch drawn uniformly within ``view``'s bounds,
    the camera aimed at a point of the piece's front (it lands at the image centre) from a
    distance that gives 30-90 % fill, at a height in ``view``'s range, the whole front at
    least ``margin`` px inside the frame (when no aim point on the piece allows that, one
    beside it). Returns (Zc, X0, Y0, yaw_deg, pitch_deg), or None when no such view was
    found (then the view is head-on)."""
    htot, W = layout.H + layout.base_h, layout.W
    margin = 8.0
    yaw = pitch = 0.0
    for attempt in range(150):
        if attempt % 10 == 0:  # fresh angles now and then: some pieces cannot be seen so
            yaw = float(rng.uniform(-view.yaw_max, view.yaw_max))
            pitch = float(rng.uniform(-view.pitch_max, view.pitch_max))
        a, b = np.deg2rad(yaw), np.deg2rad(pitch)
        ca, cb = np.cos(a) * np.cos(b), np.cos(b)
        fill = rng.uniform(0.3, 0.9) if rng.random() < 0.3 else rng.uniform(0.45, 0.9)
        size = max(W * np.cos(a) / cam.width, htot * cb / cam.height)
        d = float(np.clip(cam.f * size / fill, dmin / ca, dmax / ca))  # to the aim point
        fw = cam.f * W * np.cos(a) / (d * cam.width)  # the front's share of the frame
        fh = cam.f * htot * cb / (d * cam.height)
        e = 0.5 - (margin + 4.0) / min(cam.width, cam.height)
        # the aim point (the image centre), from the piece's left and from the floor: the
        # front must fit on both sides of it, the camera stand in its height range; on the
        # piece, or failing that anywhere the piece stays in the frame
        lo, hi = (0.0, 1.0) if attempt < 100 else (-np.inf, np.inf)
        u_lo, u_hi = max(lo, 1.0 - e / fw), min(hi, e / fw)
        lift = d * np.sin(b)  # the camera's height above the aim point
        h_lo = max(htot * max(lo, 1.0 - e / fh), view.height_min - lift)
        h_hi = min(htot * min(hi, e / fh), view.height_max - lift)
        if u_lo > u_hi or h_lo > h_hi:
            continue
        aim_w, aim_h = rng.uniform(u_lo, u_hi) * W, rng.uniform(h_lo, h_hi)
        axis = d * np.array([np.sin(a) * cb, np.sin(b), np.cos(a) * cb])
        Zc, X0 = float(axis[2]), float(axis[0] - aim_w)
        y_floor = float(axis[1] + aim_h)
        Y0 = y_floor - htot
        # the front (proud parts included) inside the frame, its fill in range
        turned = Camera(cam.f, cam.width, cam.height, view_rotation(yaw, pitch))
        box = [(X0 - 0.03, X0 + W + 0.03), (Y0 - 0.1, y_floor), (Zc - layout.front_t - 0.06, Zc)]
        P = np.array([[x, y, z] for x in box[0] for y in box[1] for z in box[2]])
        if (turned.to_camera(P)[:, 2] < 0.2).any():
            continue
        uv = turned.project_points(P)
        inside = (uv[:, 0] >= margin) & (uv[:, 0] <= cam.width - margin)
        inside &= (uv[:, 1] >= margin) & (uv[:, 1] <= cam.height - margin)
        ext = uv.max(axis=0) - uv.min(axis=0)
        share = max(ext[0] / cam.width, ext[1] / cam.height)
        if inside.all() and 0.3 <= share <= 0.95:
            return Zc, X0, Y0, yaw, pitch
    return None


def _front(
    quads: list[Quad], c: Cell, X0: float, Y0: float, zf: float, t: float, mat: int, rng
) -> None:
    """A door or drawer front: board with its edges, shaker/glass panel and handles."""
    assert c.front is not None
    x0, y0, x1, y1 = c.front[0] + X0, c.front[1] + Y0, c.front[2] + X0, c.front[3] + Y0
    grain_t = c.kind == "door" or rng.random() < 0.3
    face = Quad(2, zf, (x0, x1), (y0, y1), mat, grain_t=grain_t)
    quads.append(face)
    if t > 1e-4:
        for q in (
            Quad(0, x0, (zf, zf + t), (y0, y1), mat),
            Quad(0, x1, (zf, zf + t), (y0, y1), mat),
            Quad(1, y0, (x0, x1), (zf, zf + t), mat),
            Quad(1, y1, (x0, x1), (zf, zf + t), mat),
        ):
            quads.append(q)
    if c.style in ("shaker", "glass"):
        m = min(rng.uniform(0.035, 0.08), 0.22 * min(x1 - x0, y1 - y0))
        hx0, hx1, hy0, hy1 = x0 + m, x1 - m, y0 + m, y1 - m
        face.holes.append((hx0, hx1, hy0, hy1))
        d = rng.uniform(0.004, 0.01)
        glass = c.style == "glass"
        inner = Quad(2, zf + d, (hx0, hx1), (hy0, hy1), GLASS if glass else mat, grain_t=grain_t)
        inner.missing = 0.4 if glass else 0.0
        quads += [
            inner,
            Quad(0, hx0, (zf, zf + d), (hy0, hy1), mat),
            Quad(0, hx1, (zf, zf + d), (hy0, hy1), mat),
        ]
        quads += [
            Quad(1, hy0, (hx0, hx1), (zf, zf + d), mat),
            Quad(1, hy1, (hx0, hx1), (zf, zf + d), mat),
        ]
    for h in c.handles:
        a0, b0, a1, b1 = h.rect[0] + X0, h.rect[1] + Y0, h.rect[2] + X0, h.rect[3] + Y0
        if h.kind == "knob":
            quads.append(Quad(2, zf - h.proud, (a0, a1), (b0, b1), METAL, disk=True))
            r = (a1 - a0) * 0.3
            cx, cy = (a0 + a1) / 2, (b0 + b1) / 2
            add_box(quads, cx - r, cx + r, cy - r, cy + r, zf - h.proud, zf, METAL)
        elif h.kind == "grip":
            face.holes.append((a0, a1, b0, b1))
            quads.append(Quad(2, zf + h.proud, (a0, a1), (b0, b1), CAVITY))
            quads += [Quad(0, a0, (zf, zf + h.proud), (b0, b1), mat, shade=0.6)]
            quads += [Quad(0, a1, (zf, zf + h.proud), (b0, b1), mat, shade=0.6)]
            quads += [Quad(1, b0, (a0, a1), (zf, zf + h.proud), mat, shade=0.4)]
            quads += [Quad(1, b1, (a0, a1), (zf, zf + h.proud), mat, shade=0.8)]
        else:
            add_box(quads, a0, a1, b0, b1, zf - h.proud, zf, METAL)
            if h.kind == "cup":  # the pull's shadowed underside
                quads.append(
                    Quad(2, zf - h.proud * 0.5, (a0, a1), (b0 + 0.6 * (b1 - b0), b1), CAVITY)
                )


def _ring(
    quads: list[Quad],
    box: tuple,
    width: float,
    z: float,
    mat: int,
    grain_t: bool,
    shades: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
) -> tuple:
    """A frame of ``width`` just inside ``box`` (x0, x1, y0, y1) as four z-plane strips at
    depth ``z``, shaded (top, bottom, left, right) as slopes facing that way would be lit;
    returns the box inside it."""
    x0, x1, y0, y1 = box
    st, sb, sl, sr = shades
    quads += [
        Quad(2, z, (x0, x1), (y0, y0 + width), mat, shade=st, grain_t=grain_t),
        Quad(2, z, (x0, x1), (y1 - width, y1), mat, shade=sb, grain_t=grain_t),
        Quad(2, z, (x0, x0 + width), (y0 + width, y1 - width), mat, shade=sl, grain_t=grain_t),
        Quad(2, z, (x1 - width, x1), (y0 + width, y1 - width), mat, shade=sr, grain_t=grain_t),
    ]
    return (x0 + width, x1 - width, y0 + width, y1 - width)


def _walls(quads: list[Quad], box: tuple, z0: float, z1: float, mat: int) -> None:
    """The four side walls of a recess (x0, x1, y0, y1) from depth z0 back to z1."""
    x0, x1, y0, y1 = box
    quads += [
        Quad(0, x0, (z0, z1), (y0, y1), mat),
        Quad(0, x1, (z0, z1), (y0, y1), mat),
        Quad(1, y0, (x0, x1), (z0, z1), mat, grain_t=False),
        Quad(1, y1, (x0, x1), (z0, z1), mat, grain_t=False),
    ]


def _styled_front(
    quads: list[Quad],
    recesses: list[Recess],
    c: Cell,
    X0: float,
    Y0: float,
    zf: float,
    t: float,
    mat: int,
    rng: np.random.Generator,
    behind: float,
    hinges: bool,
) -> tuple | None:
    """A door or drawer front of a mix's style (``furniseg.data.styles.FRONTS``), its relief
    as real geometry: recessed and raised panels with their frame's shadow, louvres,
    grooves, mouldings, a glass insert with the cabinet's contents behind it, handles
    that cast their shadow on the face; ``behind``: depth of the cabinet's back. Returns
    the glass insert's window (x0, x1, y0, y1), which nothing behind the front may hide,
    or None."""
    assert c.front is not None
    x0, y0, x1, y1 = c.front[0] + X0, c.front[1] + Y0, c.front[2] + X0, c.front[3] + Y0
    w, h = x1 - x0, y1 - y0
    grain_t = c.kind == "door" or rng.random() < 0.3
    face = Quad(2, zf, (x0, x1), (y0, y1), mat, grain_t=grain_t)
    quads.append(face)
    if t > 1e-4:
        quads += [
            Quad(0, x0, (zf, zf + t), (y0, y1), mat),
            Quad(0, x1, (zf, zf + t), (y0, y1), mat),
            Quad(1, y0, (x0, x1), (zf, zf + t), mat),
            Quad(1, y1, (x0, x1), (zf, zf + t), mat),
        ]
    style = c.style
    window = None
    m = min(rng.uniform(0.04, 0.09), 0.22 * min(w, h))  # stile and rail width
    panel = (x0 + m, x1 - m, y0 + m, y1 - m)
    if style in ("shaker", "raised", "louvred", "glass") and min(w, h) > 2.5 * m:
        face.holes.append(panel)
        d = rng.uniform(0.006, 0.012)
        k = len(recesses)
        recesses.append(Recess(*panel, zf, zf + d, occlusion=0.1))
        n0 = len(quads)
        _walls(quads, panel, zf, zf + d, mat)
        if style == "shaker":
            quads.append(Quad(2, zf + d, panel[:2], panel[2:], mat, grain_t=grain_t, recess=k))
        elif style == "raised":  # a groove, then a bevel rising in steps to the field
            inner = _ring(quads, panel, min(0.012, 0.1 * (panel[1] - panel[0])), zf + d, mat,
                          grain_t)  # fmt: skip
            bevel = min(
                rng.uniform(0.02, 0.04), 0.2 * min(inner[1] - inner[0], inner[3] - inner[2])
            )
            for step in range(3):
                z = zf + d * (0.75 - 0.25 * step)
                inner = _ring(quads, inner, bevel / 3, z, mat, grain_t, (1.15, 0.7, 1.05, 0.85))
            quads.append(Quad(2, zf + d * 0.2, inner[:2], inner[2:], mat, grain_t=grain_t))
        elif style == "louvred":  # slats: a lit upper face, a shaded underside, a dark slot
            pitch = rng.uniform(0.025, 0.045)
            y = panel[2]
            while y < panel[3] - 1e-4:
                ya, yb, yc = y + 0.55 * pitch, y + 0.85 * pitch, y + pitch
                for lo, hi, shade in ((y, ya, 1.1), (ya, yb, 0.55), (yb, yc, 0.2)):
                    quads.append(Quad(2, zf + d * 0.3, panel[:2], (lo, min(hi, panel[3])), mat,
                                      shade=shade, grain_t=False, recess=k))  # fmt: skip
                y = yc
        else:  # glass: the cabinet's inside and its contents, seen through the pane
            window = panel
            back = Recess(*panel, zf, behind, occlusion=0.5)
            kb = len(recesses)
            recesses.append(back)
            quads.append(Quad(2, behind, panel[:2], panel[2:], INTERIOR, recess=kb, missing=0.3))
            if rng.random() < 0.8:
                _objects(quads, back, kb, rng, filled=True)
        for q in quads[n0:]:
            if q.recess < 0:
                q.recess = k
    elif style == "grooved":  # V-joints: narrow grooves across the face
        vertical = c.kind == "door" or rng.random() < 0.5
        pitch = rng.uniform(0.06, 0.12)
        gw, gd = rng.uniform(0.003, 0.006), rng.uniform(0.002, 0.004)
        lo, hi = (x0, x1) if vertical else (y0, y1)
        for a in np.arange(lo + pitch, hi - pitch / 2, pitch):
            g = (a, a + gw, y0, y1) if vertical else (x0, x1, a, a + gw)
            face.holes.append(g)
            quads.append(Quad(2, zf + gd, g[:2], g[2:], mat, shade=0.45, grain_t=grain_t))
            _walls(quads, g, zf, zf + gd, mat)
    elif style == "moulded" and min(w, h) > 3 * m:  # a bead standing proud, inset from the edge
        bw, bp = rng.uniform(0.008, 0.018), rng.uniform(0.004, 0.008)
        for bx0, bx1, by0, by1 in (
            (panel[0], panel[1], panel[2], panel[2] + bw),
            (panel[0], panel[1], panel[3] - bw, panel[3]),
            (panel[0], panel[0] + bw, panel[2] + bw, panel[3] - bw),
            (panel[1] - bw, panel[1], panel[2] + bw, panel[3] - bw),
        ):
            add_box(quads, bx0, bx1, by0, by1, zf - bp, zf, mat)
            face.casters.append((bx0, bx1, by0, by1, zf - bp, zf - 1e-4))
    if hinges and c.kind == "door" and c.hinge in ("L", "R", "T", "B"):
        for f in (0.12, 0.88):  # two barrel hinges on the hinge side
            if c.hinge in ("L", "R"):
                hx = x0 - 0.004 if c.hinge == "L" else x1 - 0.006
                hy = y0 + f * h
                add_box(quads, hx, hx + 0.01, hy - 0.025, hy + 0.025, zf - 0.006, zf, METAL)
            else:
                hy = y0 - 0.004 if c.hinge == "T" else y1 - 0.006
                hx = x0 + f * w
                add_box(quads, hx - 0.025, hx + 0.025, hy, hy + 0.01, zf - 0.006, zf, METAL)
    for hd in c.handles:
        a0, b0, a1, b1 = hd.rect[0] + X0, hd.rect[1] + Y0, hd.rect[2] + X0, hd.rect[3] + Y0
        if hd.kind == "grip":
            face.holes.append((a0, a1, b0, b1))
            quads.append(Quad(2, zf + hd.proud, (a0, a1), (b0, b1), CAVITY))
            _walls(quads, (a0, a1, b0, b1), zf, zf + hd.proud, mat)
            continue
        if hd.kind == "knob":
            quads.append(Quad(2, zf - hd.proud, (a0, a1), (b0, b1), METAL, disk=True))
            r = (a1 - a0) * 0.3
            cx, cy = (a0 + a1) / 2, (b0 + b1) / 2
            add_box(quads, cx - r, cx + r, cy - r, cy + r, zf - hd.proud, zf, METAL)
            face.casters.append((cx - r, cx + r, cy - r, cy + r, zf - hd.proud, zf - 1e-4))
            continue
        add_box(quads, a0, a1, b0, b1, zf - hd.proud, zf, METAL)
        face.casters.append((a0, a1, b0, b1, zf - hd.proud, zf - 1e-4))
        if hd.kind in ("cup", "edge"):  # the pull's shadowed underside
            y_lo = b0 + 0.6 * (b1 - b0)
            quads.append(Quad(2, zf - hd.proud * 0.5, (a0, a1), (y_lo, b1), CAVITY))
    return window


def _objects(
    quads: list[Quad], rec: Recess, k: int, rng: np.random.Generator, filled: bool = False
) -> None:
    """Books or boxes standing on a shelf board, covering at most half of the opening;
    ``filled``: the compartment as people fill it (books, boxes, stacks of folded clothes
    or dishes, clutter) across most of its width."""
    if filled:
        _filled(quads, rec, k, rng)
        return
    w, h = rec.x1 - rec.x0, rec.y1 - rec.y0
    depth = rec.z_back - rec.z_open
    budget = w * rng.uniform(0.2, 0.5)
    x = rec.x0 + rng.uniform(0.005, max(0.006, w - budget))
    books = rng.random() < 0.6
    end = x + budget
    while x < end - 0.01:
        bw = rng.uniform(0.015, 0.05) if books else rng.uniform(0.06, 0.3)
        bw = min(bw, end - x)
        bh = h * rng.uniform(0.45, 0.85)
        bd = min(depth * 0.9, rng.uniform(0.1, 0.3))
        z0 = rec.z_open + rng.uniform(0.01, max(0.011, depth - bd - 0.005))
        mat = OBJ0 + int(rng.integers(N_OBJECT_MATS))
        add_box(quads, x, x + bw, rec.y1 - bh, rec.y1 - 1e-4, z0, z0 + bd, mat, recess=k)
        x += bw + (rng.uniform(0.0, 0.004) if books else rng.uniform(0.01, 0.06))


def _filled(quads: list[Quad], rec: Recess, k: int, rng: np.random.Generator) -> None:
    w, h = rec.x1 - rec.x0, rec.y1 - rec.y0
    depth = rec.z_back - rec.z_open
    x = rec.x0 + rng.uniform(0.0, 0.08 * w)
    end = rec.x1 - rng.uniform(0.0, 0.1 * w)
    while x < end - 0.01:
        kind = str(rng.choice(["books", "box", "stack", "clutter"], p=[0.4, 0.2, 0.25, 0.15]))
        mat = OBJ0 + int(rng.integers(N_OBJECT_MATS))
        if kind == "books":  # a run of books of varied height and colour
            run_end = min(end, x + rng.uniform(0.1, 0.5))
            while x < run_end - 0.01:
                bw = min(rng.uniform(0.015, 0.05), run_end - x)
                bh = h * rng.uniform(0.5, 0.92)
                bd = min(depth * 0.9, rng.uniform(0.12, 0.3))
                z0 = rec.z_open + rng.uniform(0.005, max(0.006, depth - bd - 0.005))
                m = OBJ0 + int(rng.integers(N_OBJECT_MATS))
                add_box(quads, x, x + bw, rec.y1 - bh, rec.y1 - 1e-4, z0, z0 + bd, m, recess=k)
                x += bw + rng.uniform(0.0, 0.003)
        elif kind == "stack":  # folded clothes, towels or plates, one on another
            sw = min(rng.uniform(0.15, 0.35), end - x)
            layer = rng.uniform(0.01, 0.04)
            top = rec.y1 - h * rng.uniform(0.3, 0.9)
            y = rec.y1
            z0 = rec.z_open + rng.uniform(0.01, max(0.011, depth * 0.4))
            while y - layer > top:
                m = mat if rng.random() < 0.6 else OBJ0 + int(rng.integers(N_OBJECT_MATS))
                jitter = rng.uniform(-0.01, 0.01)
                add_box(quads, x + jitter, x + sw + jitter, y - layer, y - 1e-4, z0,
                        z0 + min(depth * 0.8, 0.3), m, recess=k)  # fmt: skip
                y -= layer
            x += sw + rng.uniform(0.01, 0.04)
        else:  # a box, or clutter: small things at varied depth
            bw = min(rng.uniform(0.06, 0.3) if kind == "box" else rng.uniform(0.03, 0.1), end - x)
            bh = h * (rng.uniform(0.3, 0.85) if kind == "box" else rng.uniform(0.1, 0.4))
            bd = min(depth * 0.9, rng.uniform(0.08, 0.3))
            z0 = rec.z_open + rng.uniform(0.0, max(0.001, depth - bd - 0.005))
            add_box(quads, x, x + bw, rec.y1 - bh, rec.y1 - 1e-4, z0, z0 + bd, mat, recess=k)
            x += bw + rng.uniform(0.005, 0.05)


def _room(
    quads: list[Quad], rng, layout: Layout, X0: float, Zc: float, y_floor: float, z_wall: float
) -> None:
    """Room dressing that is not part of the front: a skirting board, and sometimes a plain
    neighbouring unit beside the furniture (never in front of it, so it cannot occlude it)."""
    if rng.random() < 0.5:
        h = rng.uniform(0.04, 0.12)
        mat = WALL if rng.random() < 0.5 else OBJ0 + 1
        add_box(quads, -50.0, 50.0, y_floor - h, y_floor, z_wall - 0.015, z_wall, mat, shade=1.1)
    if rng.random() < 0.3:
        wn, hn = rng.uniform(0.3, 1.0), rng.uniform(0.5, 2.2)
        z0 = Zc + rng.uniform(0.0, 0.15)
        dn = min(rng.uniform(0.3, 0.6), z_wall - 0.005 - z0)
        gap = rng.uniform(0.0, 0.3)
        x0 = X0 - gap - wn if rng.random() < 0.5 else X0 + layout.W + gap
        mat = int(rng.choice([FRONT, CARCASS, OBJ0 + 2]))
        add_box(quads, x0, x0 + wn, y_floor - hn, y_floor - 1e-4, z0, z0 + dn, mat)
        if rng.random() < 0.5:
            xm = x0 + wn * rng.uniform(0.3, 0.7)
            quads.append(Quad(2, z0 - 1e-4, (xm, xm + 0.004), (y_floor - hn, y_floor), CAVITY))


def _wall_things(
    quads: list[Quad],
    rng: np.random.Generator,
    layout: Layout,
    X0: float,
    Y0: float,
    y_floor: float,
    z_wall: float,
) -> None:
    """Framed pictures beside or above the piece and sockets near the floor: rectangles on
    the wall that are no element of it (never overlapping it, seen from the front)."""
    W = layout.W
    for _ in range(int(rng.integers(1, 4))):
        pw, ph = rng.uniform(0.2, 0.7), rng.uniform(0.2, 0.6)
        side = rng.random()
        if side < 0.4:
            x0 = X0 - rng.uniform(0.1, 0.6) - pw
        elif side < 0.8:
            x0 = X0 + W + rng.uniform(0.1, 0.6)
        else:
            x0 = X0 + rng.uniform(-0.2, max(-0.19, W - pw + 0.2))
        top = Y0 - rng.uniform(0.15, 0.6) - ph if side >= 0.8 else y_floor - rng.uniform(0.9, 1.9)
        fw, fd = rng.uniform(0.015, 0.05), rng.uniform(0.01, 0.03)
        frame = OBJ0 + int(rng.integers(N_OBJECT_MATS))
        add_box(quads, x0, x0 + pw, top, top + ph, z_wall - fd, z_wall, frame)
        inner = OBJ0 + int(rng.integers(N_OBJECT_MATS))
        quads.append(Quad(2, z_wall - fd - 1e-4, (x0 + fw, x0 + pw - fw), (top + fw, top + ph - fw),
                          inner, shade=rng.uniform(0.6, 1.2)))  # fmt: skip
    for _ in range(int(rng.integers(0, 3))):  # sockets and switches
        sw = rng.uniform(0.07, 0.09)
        x0 = (
            X0 - rng.uniform(0.1, 1.0) - sw
            if rng.random() < 0.5
            else X0 + W + rng.uniform(0.1, 1.0)
        )
        y0 = (
            y_floor - rng.uniform(0.2, 0.4)
            if rng.random() < 0.6
            else y_floor - rng.uniform(1.0, 1.2)
        )
        add_box(quads, x0, x0 + sw, y0, y0 + sw, z_wall - 0.01, z_wall, WALL, shade=1.15)


def _floor_clutter(
    quads: list[Quad],
    rng: np.random.Generator,
    layout: Layout,
    X0: float,
    y_floor: float,
    z_front: float,
) -> None:
    """A few things on the floor in front of the piece (a basket, a bin, a box), hiding the
    lower part of its lowest fronts; the elements' boxes stay those of the whole fronts,
    as an annotator draws them."""
    for _ in range(int(rng.integers(1, 4))):
        w, h = rng.uniform(0.15, 0.45), rng.uniform(0.08, min(0.35, 0.3 * layout.H))
        d = rng.uniform(0.15, 0.4)
        x0 = X0 + rng.uniform(-0.1, layout.W - 0.05)
        z0 = max(z_front - rng.uniform(0.05, 0.6) - d, 0.4)  # never at the camera
        mat = OBJ0 + int(rng.integers(N_OBJECT_MATS))
        if z0 + d < z_front - 0.01:
            add_box(quads, x0, x0 + w, y_floor - h, y_floor - 1e-4, z0, z0 + d, mat)


def _side_panels(
    quads: list[Quad],
    rng: np.random.Generator,
    layout: Layout,
    X0: float,
    Y0: float,
    Zc: float,
    y_floor: float,
    worktop: tuple[float, float] | None,
) -> None:
    """End panels: a 16-25 mm slab beside each side of the carcass, from under the worktop
    (or the top) to the floor, flush with the fronts or standing up to 20 mm proud of them --
    a long strong vertical edge just outside the outermost elements."""
    pt, proud = rng.uniform(0.016, 0.025), rng.choice([0.0, rng.uniform(0.003, 0.02)])
    top = Y0 if worktop is None else worktop[0] + 1e-3
    z0 = Zc - layout.front_t - proud
    mat = int(rng.choice([CARCASS, FRONT]))
    for x0 in (X0 - pt, X0 + layout.W):
        add_box(quads, x0, x0 + pt, top, y_floor - 1e-4, z0, Zc + layout.D, mat)


def _sink(
    quads: list[Quad],
    rng: np.random.Generator,
    layout: Layout,
    X0: float,
    Zc: float,
    y_top: float,
    z_edge: float,
) -> None:
    """A sink in a kitchen worktop: its steel rim a few mm proud of the top, set back from
    the front edge, and a tap standing behind it (a column and a spout reaching forward)."""
    sw = min(rng.uniform(0.4, 0.8), 0.8 * layout.W)
    sx = X0 + rng.uniform(0.1, 0.9) * (layout.W - sw)
    zs = z_edge + rng.uniform(0.05, 0.1)
    add_box(quads, sx, sx + sw, y_top - rng.uniform(0.002, 0.006), y_top, zs, zs + 0.4, METAL)
    tx, tw = sx + sw / 2, rng.uniform(0.025, 0.04)
    th, zt = rng.uniform(0.15, 0.35), zs + 0.45
    add_box(quads, tx - tw / 2, tx + tw / 2, y_top - th, y_top, zt, zt + tw, METAL)
    reach = rng.uniform(0.12, 0.22)
    add_box(quads, tx - tw / 2, tx + tw / 2, y_top - th, y_top - th + tw, zt - reach, zt, METAL)


def _project_box(cam: Camera, r: tuple, X0: float, Y0: float, z: float) -> list[float]:
    """The image box of the rectangle ``r`` (x0, y0, x1, y1, offset by X0, Y0) at depth z:
    the axis-aligned bounds of its projected corners."""
    if cam.rot is not None:
        x0, y0, x1, y1 = X0 + r[0], Y0 + r[1], X0 + r[2], Y0 + r[3]
        P = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
        uv = cam.project_points(P)
        return [*(float(v) for v in uv.min(axis=0)), *(float(v) for v in uv.max(axis=0))]
    u0, v0 = cam.project(X0 + r[0], Y0 + r[1], z)
    u1, v1 = cam.project(X0 + r[2], Y0 + r[3], z)
    return [u0, v0, u1, v1]


def _attrs(cam: Camera, c: Cell, X0: float, Y0: float, zf: float, rect: tuple) -> dict:
    """The element's robot-ready annotation: its handles' image boxes (each at the depth of
    its own front face: a bar or knob stands proud, a grip is cut in), motion, hinge and the
    corners of its face (or opening) in the world frame, metres: TL, TR, BR, BL (the
    generator moves them to the camera frame)."""
    hb = [
        _project_box(cam, h.rect, X0, Y0, zf if h.kind == "grip" else zf - h.proud)
        for h in c.handles
    ]
    out: dict = {
        "handles": np.asarray(hb, dtype=np.float64).reshape(-1, 4),
        "motion": MOTION[c.kind],
        "corners": np.array(
            [
                [X0 + x, Y0 + y, zf]
                for x, y in (
                    (rect[0], rect[1]),
                    (rect[2], rect[1]),
                    (rect[2], rect[3]),
                    (rect[0], rect[3]),
                )
            ]
        ),
    }
    if c.kind == "door":
        out["hinge"] = HINGE[c.hinge]
    return out


def _clip_shelves(boxes: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """A proud front next to an opening hides a sliver of it in perspective: the visible
    opening is the true IE, so shelf boxes give way to overlapping fronts."""
    for i in np.flatnonzero(labels == 2):
        for j in np.flatnonzero(labels != 2):
            a, b = boxes[i], boxes[j]
            ox = min(a[2], b[2]) - max(a[0], b[0])
            oy = min(a[3], b[3]) - max(a[1], b[1])
            if ox <= 0 or oy <= 0:
                continue
            if ox < oy:
                if b[0] <= a[0]:
                    a[0] = b[2]
                else:
                    a[2] = b[0]
            elif b[1] <= a[1]:
                a[1] = b[3]
            else:
                a[3] = b[1]
    return boxes


def build_scene(
    layout: Layout,
    cam: Camera,
    rng: np.random.Generator,
    dmin: float,
    dmax: float,
    p_objects: float,
    mix: Mix | None = None,
    view: ViewRange | None = None,
    view_rng: np.random.Generator | None = None,
) -> Scene:
    """The scene of a layout; with a style ``mix`` its fronts are built in their styles
    (``_styled_front``), open compartments filled by its share, and its pieces get
    cornices and visible hinges by theirs. With a ``view``, the camera is turned and
    placed by ``_place_view`` from ``view_rng`` (everything else draws what the head-on
    scene draws, so it is the same piece in the same room)."""
    mats = _materials(rng)
    Zc, X0, Y0 = _place_camera(layout, cam, rng, dmin, dmax)
    yaw = pitch = 0.0
    if view is not None:
        placed = _place_view(layout, cam, view_rng or rng, dmin, dmax, view)
        if placed is not None:
            Zc, X0, Y0, yaw, pitch = placed
            cam = replace(cam, rot=view_rotation(yaw, pitch))
    W, H, D = layout.W, layout.H, layout.D
    y_floor = Y0 + H + layout.base_h
    z_wall = Zc + D + rng.uniform(0.01, 0.3)
    quads: list[Quad] = []
    floor_visible = y_floor > 0.05
    quads.append(
        Quad(
            2,
            z_wall,
            (-50.0, 50.0),
            (-50.0, y_floor if floor_visible else 50.0),
            WALL,
            receiver=True,
        )
    )
    if floor_visible:
        z_near = 0.2 if cam.rot is None else 0.0  # a turned camera may look down by its feet
        quads.append(
            Quad(1, y_floor, (-50.0, 50.0), (z_near, z_wall), FLOOR, receiver=True, grain_t=False)
        )
        _room(quads, rng, layout, X0, Zc, y_floor, z_wall)
    for s in layout.strips:
        quads.append(
            Quad(
                2,
                Zc,
                (X0 + s[0], X0 + s[2]),
                (Y0 + s[1], Y0 + s[3]),
                CARCASS,
                grain_t=s[3] - s[1] > s[2] - s[0],
            )
        )
    quads.append(Quad(0, X0, (Zc, Zc + D), (Y0, Y0 + H), CARCASS, shade=0.9))
    quads.append(Quad(0, X0 + W, (Zc, Zc + D), (Y0, Y0 + H), CARCASS, shade=0.9))
    quads.append(Quad(1, Y0, (X0, X0 + W), (Zc, Zc + D), CARCASS, grain_t=False))
    worktop = None
    if layout.archetype in ("kitchen", "sideboard", "chest") and rng.random() < 0.5:
        # a worktop / top slab overhanging the carcass: a strong edge just above the front
        th, ov = rng.uniform(0.02, 0.04), rng.uniform(0.0, 0.03)
        top_mat = int(rng.choice([CARCASS, FRONT, OBJ0]))
        add_box(quads, X0 - ov, X0 + W + ov, Y0 - th, Y0, Zc - layout.front_t - ov, Zc + D, top_mat)
        worktop = (Y0 - th, Zc - layout.front_t - ov)
    hinges = False
    if mix is not None:
        hinges = bool(rng.random() < mix.hinges)
        if rng.random() < mix.gloss:  # lacquer: the same colours, with highlights
            for i in (FRONT, FRONT2):
                mats[i] = replace(mats[i], shininess=float(rng.uniform(0.35, 0.7)))
            layout.styles["finish"] = "gloss"
        if rng.random() < mix.pictures:
            _wall_things(quads, rng, layout, X0, Y0, y_floor, z_wall)
            layout.styles["wall"] = "pictures"
        if floor_visible and rng.random() < mix.clutter:
            _floor_clutter(quads, rng, layout, X0, y_floor, Zc - layout.front_t)
            layout.styles["floor"] = "clutter"
        tall = layout.archetype in ("wardrobe", "bookcase", "locker", "mixed")
        if tall and rng.random() < mix.cornice:  # a cornice moulding on top of a tall piece
            ch, ov = rng.uniform(0.04, 0.1), rng.uniform(0.02, 0.05)
            add_box(quads, X0 - ov, X0 + W + ov, Y0 - ch, Y0, Zc - layout.front_t - ov,
                    Zc + D, CARCASS)  # fmt: skip
            layout.styles["top"] = "cornice"
        if rng.random() < mix.side_panels:
            _side_panels(quads, rng, layout, X0, Y0, Zc, y_floor, worktop)
            layout.styles["sides"] = "panels"
        if worktop is not None and layout.archetype == "kitchen" and rng.random() < mix.sink:
            _sink(quads, rng, layout, X0, Zc, *worktop)
            layout.styles["top"] = "sink"
    if layout.base == "plinth":
        setback = rng.uniform(0.0, 0.06)
        quads.append(
            Quad(2, Zc + setback, (X0 + 0.01, X0 + W - 0.01), (Y0 + H, y_floor), CARCASS, shade=0.6)
        )
    elif layout.base == "legs":
        lw = rng.uniform(0.025, 0.05)
        for lx in (X0 + 0.02, X0 + W - 0.02 - lw):
            for lz in (Zc + 0.02, Zc + D - 0.06):
                add_box(
                    quads,
                    lx,
                    lx + lw,
                    Y0 + H,
                    y_floor - 1e-4,
                    lz,
                    lz + lw,
                    METAL if rng.random() < 0.5 else CARCASS,
                )
    t = layout.front_t
    zf = Zc - t
    recesses: list[Recess] = []
    boxes, labels, attrs = [], [], []
    two_tone = rng.random() < 0.5
    for c in layout.cells:
        x0, y0, x1, y1 = X0 + c.rect[0], Y0 + c.rect[1], X0 + c.rect[2], Y0 + c.rect[3]
        if c.kind == "shelf":
            zb = Zc + D - rng.uniform(0.005, 0.02)
            rec = Recess(x0, x1, y0, y1, Zc, zb)
            k = len(recesses)
            recesses.append(rec)
            quads.append(Quad(2, zb, (x0, x1), (y0, y1), INTERIOR, recess=k))
            quads.append(Quad(0, x0, (Zc, zb), (y0, y1), CARCASS, recess=k))
            quads.append(Quad(0, x1, (Zc, zb), (y0, y1), CARCASS, recess=k))
            quads.append(Quad(1, y0, (x0, x1), (Zc, zb), CARCASS, recess=k, grain_t=False))
            quads.append(Quad(1, y1, (x0, x1), (Zc, zb), CARCASS, recess=k, grain_t=False))
            if mix is not None and rng.random() < mix.filled:
                _objects(quads, rec, k, rng, filled=True)
                layout.styles["shelves"] = "filled"
            elif rng.random() < p_objects:
                _objects(quads, rec, k, rng)
            boxes.append(_project_box(cam, c.rect, X0, Y0, Zc))
            attrs.append(_attrs(cam, c, X0, Y0, Zc, c.rect))
        else:
            assert c.front is not None
            fx0, fy0, fx1, fy1 = X0 + c.front[0], Y0 + c.front[1], X0 + c.front[2], Y0 + c.front[3]
            if layout.overlay:  # the shadowed gap between neighbouring proud fronts
                g = layout.gap
                gap_q = Quad(
                    2, Zc - 5e-4, (fx0 - g, fx1 + g), (fy0 - g, fy1 + g), CAVITY, shade=0.8
                )
            else:
                gap_q = Quad(2, Zc + 0.012, (x0, x1), (y0, y1), CAVITY, missing=0.2)
            quads.append(gap_q)
            mat = FRONT2 if (two_tone and c.kind == "drawer") else FRONT
            if mix is None:
                _front(quads, c, X0, Y0, zf, t, mat, rng)
            else:
                behind = Zc + D - 0.02
                window = _styled_front(quads, recesses, c, X0, Y0, zf, t, mat, rng, behind, hinges)
                if window is not None:  # the glass insert looks into the cabinet
                    gap_q.holes.append(window)
            boxes.append(_project_box(cam, c.front, X0, Y0, zf))
            attrs.append(_attrs(cam, c, X0, Y0, zf, c.front))
        labels.append(LABEL_INDEX[c.kind])
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    lab = np.asarray(labels, dtype=np.int64)
    # the front face: the carcass's front and every element's face or opening, in the plane
    # of the doors and drawers (of the openings when there are none)
    rects = [(0.0, 0.0, W, H)] + [c.front or c.rect for c in layout.cells]
    r = np.asarray(rects, dtype=np.float64)
    fx0, fy0, fx1, fy1 = (
        X0 + r[:, 0].min(),
        Y0 + r[:, 1].min(),
        X0 + r[:, 2].max(),
        Y0 + r[:, 3].max(),
    )
    z_face = zf if any(c.kind != "shelf" for c in layout.cells) else Zc
    front_corners = np.array(
        [[fx0, fy0, z_face], [fx1, fy0, z_face], [fx1, fy1, z_face], [fx0, fy1, z_face]]
    )
    if cam.rot is None:  # head-on: shelves give way to proud fronts; the front bounds all boxes
        b = _clip_shelves(b, lab)
        u0, v0 = cam.project(X0, Y0, Zc)
        u1, v1 = cam.project(X0 + W, Y0 + H, Zc)
        if len(b):
            u0, v0 = min(u0, b[:, 0].min()), min(v0, b[:, 1].min())
            u1, v1 = max(u1, b[:, 2].max()), max(v1, b[:, 3].max())
        quad = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]], dtype=np.float64)
    else:  # as an annotator draws it: the front face's projected corners
        quad = cam.project_points(front_corners)
    Ld = np.array([rng.uniform(-0.7, 0.7), rng.uniform(0.15, 1.0), rng.uniform(0.35, 1.0)])
    light = Light(
        Ld / np.linalg.norm(Ld),
        float(rng.uniform(0.25, 0.6)),
        float(rng.uniform(0.5, 0.9)),
        rng.uniform(0.92, 1.08, 3).astype(np.float32),
    )
    occluder = (X0, X0 + W, Y0, y_floor, Zc - t, Zc + D)
    view_rec = {"yaw_deg": yaw, "pitch_deg": pitch, "height_m": y_floor}
    return Scene(
        quads,
        mats,
        cam,
        light,
        recesses,
        occluder,
        b,
        lab,
        quad,
        Zc,
        attrs,
        view_rec,
        front_corners,
    )
