"""Furniture layout: the carcass and its front subdivided into modules, in metres.

Front coordinates: origin at the carcass face's top-left corner, x to the right, y down.
A layout is pure geometry (no camera, no colours); ``scene`` turns it into 3D surfaces.
"""

from __future__ import annotations

import numpy as np

from furniseg.data.handles import place_handles
from furniseg.data.parts import Cell, Layout, Rect, Sides
from furniseg.data.styles import Mix

ARCHETYPES: dict[str, float] = {
    "wardrobe": 0.13,
    "kitchen": 0.14,
    "chest": 0.10,
    "locker": 0.10,
    "bookcase": 0.14,
    "sideboard": 0.14,
    "grid": 0.13,
    "mixed": 0.12,
    "nightstand": 0.05,
}


class _Builder:
    """Recursive splitting of the front into modules; records carcass strips and leaf cells."""

    def __init__(
        self, rng: np.random.Generator, t_div: float, min_size: float, mix: Mix | None = None
    ) -> None:
        self.rng = rng
        self.t = t_div
        self.min = min_size
        self.cells: list[Cell] = []
        self.strips: list[Rect] = []
        # with a style mix: one door and one drawer front style per piece, and whether the
        # fronts sit in a face frame (rails between drawers always); None: the classic draws
        self.mix = mix
        self.door_style = "slab"
        self.drawer_style = "slab"
        self.face_frame = False

    def max_pieces(self, length: float, t: float, min_size: float | None = None) -> int:
        m = self.min if min_size is None else min_size
        return max(1, int((length + t) // (m + t)))

    def split(
        self, r: Rect, s: Sides, axis: int, fracs: list[float], t: float | None = None
    ) -> list[tuple[Rect, Sides]]:
        """Cut ``r`` into pieces along x (axis 0) or y (axis 1), dividers of thickness ``t``."""
        t = self.t if t is None else t
        lo, hi = (r[0], r[2]) if axis == 0 else (r[1], r[3])
        k = min(len(fracs), self.max_pieces(hi - lo, t))
        f = np.asarray(fracs[:k], dtype=float)
        sizes = (hi - lo - t * (k - 1)) * f / f.sum()
        if k > 1 and sizes.min() < self.min:  # graded sizes too extreme: fall back to equal
            sizes = np.full(k, (hi - lo - t * (k - 1)) / k)
        out = []
        a = lo
        for i, size in enumerate(sizes):
            b = a + float(size)
            if axis == 0:
                sub = (a, r[1], b, r[3])
                sides = (s[0] if i == 0 else t, s[1], s[2] if i == k - 1 else t, s[3])
            else:
                sub = (r[0], a, r[2], b)
                sides = (s[0], s[1] if i == 0 else t, s[2], s[3] if i == k - 1 else t)
            out.append((sub, sides))
            if i < k - 1 and t > 0:
                self.strips.append((b, r[1], b + t, r[3]) if axis == 0 else (r[0], b, r[2], b + t))
            a = b + t
        return out

    def fracs(self, k: int, spread: float = 0.0) -> list[float]:
        return list(1.0 + spread * self.rng.random(k))

    def door(self, r: Rect, s: Sides, double: bool | None = None) -> None:
        w, h = r[2] - r[0], r[3] - r[1]
        if self.mix is not None:
            self._styled_door(r, s, double)
            return
        if double is None:
            double = w > 1.0 or (w > 0.6 and self.rng.random() < 0.6)
        double = double and w / 2 >= self.min
        style = str(self.rng.choice(["flat", "shaker", "glass"], p=[0.55, 0.3, 0.15]))
        if style == "glass" and (h < 0.35 or w < 0.25):
            style = "flat"
        if double:
            (ra, sa), (rb, sb) = self.split(r, s, 0, [1.0, 1.0], t=0.0)
            self.cells.append(Cell("door", ra, sa, hinge="L", style=style))
            self.cells.append(Cell("door", rb, sb, hinge="R", style=style))
        else:
            hinge = "L" if self.rng.random() < 0.5 else "R"
            self.cells.append(Cell("door", r, s, hinge=hinge, style=style))

    def _styled_door(self, r: Rect, s: Sides, double: bool | None) -> None:
        """A door of the piece's front style: a flap hinged at the top or bottom when the
        opening is wide and short (wall units, above-oven units), else side-hung, single
        or a pair."""
        assert self.mix is not None
        w, h = r[2] - r[0], r[3] - r[1]
        style = self.door_style
        if style == "glass" and (h < 0.35 or w < 0.25):
            style = "slab"
        if w > 1.3 * h and h < 0.75 and self.rng.random() < self.mix.flaps:
            hinge = "T" if self.rng.random() < 0.6 else "B"
            self.cells.append(Cell("door", r, s, hinge=hinge, style=style))
            return
        if double is None:
            double = w > 1.0 or (w > 0.6 and self.rng.random() < 0.6)
        if double and w / 2 >= self.min:
            (ra, sa), (rb, sb) = self.split(
                r,
                s,
                0,
                [1.0, 1.0],
                t=self.t if self.face_frame and self.rng.random() < 0.5 else 0.0,
            )
            self.cells.append(Cell("door", ra, sa, hinge="L", style=style))
            self.cells.append(Cell("door", rb, sb, hinge="R", style=style))
        else:
            hinge = "L" if self.rng.random() < 0.5 else "R"
            self.cells.append(Cell("door", r, s, hinge=hinge, style=style))

    def drawers(self, r: Rect, s: Sides, n: int | None = None, graded: bool | None = None) -> None:
        h = r[3] - r[1]
        t = self.t if self.rng.random() < 0.5 else 0.0  # rails between drawers, or gaps only
        if self.face_frame:
            t = self.t
        n_max = min(6, self.max_pieces(h, t))
        if n is None:
            n = int(self.rng.integers(min(2, n_max), n_max + 1))
        n = max(1, min(n, n_max))
        if graded is None:
            graded = self.rng.random() < 0.4
        fr = list(np.linspace(1.0, 1.8, n)) if graded else [1.0] * n
        style = "shaker" if self.rng.random() < 0.2 else "flat"
        if self.mix is not None:
            style = self.drawer_style
        for sub, sides in self.split(r, s, 1, fr, t=t):
            self.cells.append(Cell("drawer", sub, sides, style=style))

    def shelf(self, r: Rect, s: Sides, n: int | None = None) -> None:
        h = r[3] - r[1]
        n_max = min(5, self.max_pieces(h, self.t, max(self.min, 0.2)))
        if n is None:
            n = int(self.rng.integers(1, n_max + 1))
        for sub, sides in self.split(r, s, 1, [1.0] * max(1, min(n, n_max))):
            self.cells.append(Cell("shelf", sub, sides))

    def leaf(self, r: Rect, s: Sides, p: tuple[float, float, float, float]) -> None:
        """One module: door, drawer stack, open shelves, or a drawer above a door."""
        kind = int(self.rng.choice(4, p=np.asarray(p) / sum(p)))
        h = r[3] - r[1]
        if kind == 3 and h > 3 * self.min + self.t:
            top, bottom = self.split(r, s, 1, [0.22, 0.78])
            self.drawers(*top, n=1)
            self.door(*bottom)
        elif kind == 1:
            self.drawers(r, s)
        elif kind == 2:
            self.shelf(r, s)
        else:
            self.door(r, s)

    def columns(self, r: Rect, s: Sides, k: int, spread: float = 0.0) -> list[tuple[Rect, Sides]]:
        return self.split(r, s, 0, self.fracs(k, spread))


def _fill(b: _Builder, archetype: str, r: Rect, s: Sides) -> None:
    rng = b.rng
    w = r[2] - r[0]
    kmax = b.max_pieces(w, b.t)
    if archetype == "wardrobe":
        for sub in b.columns(r, s, int(rng.integers(1, min(4, kmax) + 1)), 0.5):
            u = rng.random()
            if u < 0.45:
                b.door(*sub)
            elif u < 0.7:
                top, bottom = b.split(*sub, 1, [0.72, 0.28])
                b.door(*top)
                b.drawers(*bottom)
            elif u < 0.88:
                top, bottom = b.split(*sub, 1, [0.2, 0.8])
                b.shelf(*top, n=1)
                b.door(*bottom)
            else:
                b.shelf(*sub)
    elif archetype == "kitchen":
        for sub in b.columns(r, s, int(rng.integers(1, min(4, kmax) + 1)), 0.6):
            b.leaf(*sub, p=(0.35, 0.3, 0.15, 0.2))
    elif archetype == "chest":
        k = 1 if rng.random() < 0.6 else min(2, kmax)
        for sub in b.columns(r, s, k):
            if rng.random() < 0.3 and k == 1:
                top, rest = b.split(*sub, 1, [0.25, 0.75])
                for cell in b.columns(*top, min(3, int(rng.integers(2, 4)), b.max_pieces(w, b.t))):
                    b.drawers(*cell, n=1)
                b.drawers(*rest)
            else:
                b.drawers(*sub)
    elif archetype == "locker":
        for col in b.columns(r, s, int(rng.integers(1, min(4, kmax) + 1))):
            rows = b.split(*col, 1, [1.0] * int(rng.integers(1, 5)))
            for sub in rows:
                if rng.random() < 0.12:
                    b.shelf(*sub, n=1)
                else:
                    b.door(*sub, double=False)
    elif archetype == "bookcase":
        cols = b.columns(r, s, int(rng.integers(1, min(3, kmax) + 1)), 0.3)
        closed = rng.random() < 0.45
        for sub in cols:
            if closed:
                top, bottom = b.split(*sub, 1, [0.68, 0.32])
                b.shelf(*top)
                b.leaf(*bottom, p=(0.6, 0.4, 0.0, 0.0))
            else:
                b.shelf(*sub)
    elif archetype == "sideboard":
        for sub in b.columns(r, s, int(rng.integers(2, max(2, min(4, kmax)) + 1)), 0.5):
            b.leaf(*sub, p=(0.35, 0.25, 0.25, 0.15))
    elif archetype == "grid":
        cols = b.columns(r, s, int(rng.integers(1, min(4, kmax) + 1)))
        nrows = int(rng.integers(1, 5))
        for col in cols:
            for sub in b.split(*col, 1, [1.0] * nrows):
                u = rng.random()
                if u < 0.45:
                    b.shelf(*sub, n=1)
                elif u < 0.72:
                    b.door(*sub, double=False)
                else:
                    b.drawers(*sub, n=int(rng.integers(1, 3)))
    elif archetype == "nightstand":  # small bedside units, seen from close up
        rows = b.split(r, s, 1, b.fracs(int(rng.integers(1, 4)), 0.6))
        for sub in rows:
            b.leaf(*sub, p=(0.3, 0.4, 0.3, 0.0))
    else:  # mixed: irregular recursive splits
        _mixed(b, r, s, depth=0)


def _mixed(b: _Builder, r: Rect, s: Sides, depth: int) -> None:
    w, h = r[2] - r[0], r[3] - r[1]
    can = [ax for ax, length in ((0, w), (1, h)) if b.max_pieces(length, b.t) >= 2]
    if depth >= 3 or not can or (depth > 0 and b.rng.random() < 0.35):
        b.leaf(r, s, p=(0.35, 0.25, 0.3, 0.1))
        return
    axis = int(b.rng.choice(can))
    k = int(b.rng.integers(2, 4))
    for sub in b.split(r, s, axis, b.fracs(k, 1.0)):
        _mixed(b, *sub, depth=depth + 1)


_SIZES = {  # (W range, H range, D range) in metres
    "wardrobe": ((0.8, 2.4), (1.6, 2.2), (0.5, 0.62)),
    "kitchen": ((0.4, 2.0), (0.7, 0.9), (0.5, 0.6)),
    "chest": ((0.4, 1.6), (0.6, 1.3), (0.4, 0.5)),
    "locker": ((0.6, 1.6), (0.8, 1.9), (0.4, 0.5)),
    "bookcase": ((0.4, 1.6), (0.8, 2.0), (0.25, 0.4)),
    "sideboard": ((1.0, 2.2), (0.5, 0.9), (0.4, 0.5)),
    "grid": ((0.7, 1.6), (0.7, 1.6), (0.35, 0.4)),
    "mixed": ((0.6, 2.0), (0.6, 2.0), (0.35, 0.55)),
    "nightstand": ((0.35, 0.6), (0.4, 0.7), (0.35, 0.45)),
}


def _pick(rng: np.random.Generator, shares: dict[str, float]) -> str:
    names = list(shares)
    p = np.asarray([shares[k] for k in names], dtype=np.float64)
    return str(rng.choice(names, p=p / p.sum()))


def make_layout(rng: np.random.Generator, mix: Mix | None = None) -> Layout:
    """A piece of furniture: the classic generator's draws without ``mix``, else one
    piece built in the mix's styles (``furniseg/data/styles.py``)."""
    names = list(ARCHETYPES)
    p = np.asarray([ARCHETYPES[k] for k in names])
    archetype = str(rng.choice(names, p=p / p.sum()))
    (w0, w1), (h0, h1), (d0, d1) = _SIZES[archetype]
    W, H, D = rng.uniform(w0, w1), rng.uniform(h0, h1), rng.uniform(d0, d1)
    t_side = rng.uniform(0.016, 0.04)
    t_div = rng.uniform(0.016, min(0.028, t_side))
    t_top = t_side if rng.random() < 0.7 else rng.uniform(0.016, 0.05)
    overlay = bool(rng.random() < 0.6)
    gap = rng.uniform(0.002, 0.006)
    styles: dict[str, str] = {}
    partial = 0.0
    if mix is not None:  # the piece's construction, drawn once
        door_style = _pick(rng, mix.fronts)
        drawer_style = door_style
        if door_style == "glass" or rng.random() < 0.3:  # drawers: never glass
            rest = {k: v for k, v in mix.fronts.items() if k != "glass"}
            drawer_style = _pick(rng, rest) if sum(rest.values()) > 0 else "slab"
        face_frame = bool(rng.random() < mix.face_frame)
        if face_frame:  # stiles and rails 3.5-7 cm wide; fronts inset or partly over them
            t_side = rng.uniform(0.04, 0.07)
            t_div = rng.uniform(0.035, min(0.06, t_side))
            t_top = rng.uniform(0.04, 0.08)
            overlay = bool(rng.random() < 0.5)
            partial = rng.uniform(0.2, 0.35) if overlay else 0.0
        styles = {"doors": door_style, "drawers": drawer_style}
        if face_frame:
            styles["construction"] = "face_frame"
    # elements must survive rectification to a 500-px long side with >= ~32 px per side
    b = _Builder(rng, t_div, max(0.1, 0.065 * max(W, H)), mix)
    if mix is not None:
        b.door_style, b.drawer_style = styles["doors"], styles["drawers"]
        b.face_frame = "construction" in styles
    inner = (t_side, t_top, W - t_side, H - t_side)
    _fill(b, archetype, inner, (t_side, t_top, t_side, t_side))
    b.strips += [(0, 0, t_side, H), (W - t_side, 0, W, H), (t_side, 0, W - t_side, t_top)]
    b.strips.append((t_side, H - t_side, W - t_side, H))
    front_t = rng.uniform(0.016, 0.025) if overlay else rng.choice([0.0, rng.uniform(0.003, 0.012)])
    for c in b.cells:
        if c.kind == "shelf":
            continue
        if partial:  # a face frame's partial overlay: the front covers part of each rail
            e = [partial * si for si in c.sides]
        elif overlay:
            e = [min(si, t_div) / 2 - gap / 2 for si in c.sides]
        else:
            e = [-gap] * 4
        x0, y0, x1, y1 = c.rect
        c.front = (x0 - e[0], y0 - e[1], x1 + e[2], y1 + e[3])
    u = rng.random()
    base = "plinth" if u < 0.5 else ("legs" if u < 0.8 else "none")
    base_h = {"plinth": rng.uniform(0.05, 0.12), "legs": rng.uniform(0.08, 0.2), "none": 0.0}[base]
    layout = Layout(
        archetype, W, H, D, base, base_h, overlay, float(front_t), gap, t_side, b.strips, b.cells
    )
    layout.styles = styles
    place_handles(layout, rng, mix)
    return layout
