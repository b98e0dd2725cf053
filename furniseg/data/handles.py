"""Handles placed as real furniture places them: door handles near the opening edge
(opposite the hinge) at a reachable height, drawer handles centred."""

from __future__ import annotations

import numpy as np

from furniseg.data.parts import Cell, Handle, Layout
from furniseg.data.styles import Mix

KINDS = ("bar", "knob", "cup", "grip", "none")


def _norm(shares: dict[str, float]) -> np.ndarray:
    p = np.asarray(list(shares.values()), dtype=np.float64)
    return p / p.sum()


def _door_y(c: Cell, layout: Layout, length: float, rng: np.random.Generator) -> float:
    """Vertical centre of a door handle: ~1 m above the floor on tall doors, near the top
    of low (base-unit) doors, near the bottom of high (wall-unit) doors."""
    assert c.front is not None
    y0, y1 = c.front[1], c.front[3]
    floor = layout.H + layout.base_h
    top_above_floor, bottom_above_floor = floor - y0, floor - y1
    margin = 0.04 + length / 2
    if y1 - y0 < 2 * margin + 0.02:
        return (y0 + y1) / 2
    if y1 - y0 > 1.0:
        want = floor - rng.uniform(0.95, 1.15)
    elif top_above_floor < 1.0:
        want = y0 + margin + rng.uniform(0.0, 0.03)
    elif bottom_above_floor > 1.3:
        want = y1 - margin - rng.uniform(0.0, 0.03)
    else:
        want = (y0 + y1) / 2
    return float(np.clip(want, y0 + margin, y1 - margin))


def _door_handle(c: Cell, layout: Layout, kind: str, rng: np.random.Generator) -> list[Handle]:
    assert c.front is not None
    x0, y0, x1, y1 = c.front
    w = x1 - x0
    inset = min(rng.uniform(0.03, 0.07), 0.25 * w)
    edge_x = x1 - inset if c.hinge == "L" else x0 + inset
    if kind == "knob":
        rad = rng.uniform(0.012, 0.02)
        y = _door_y(c, layout, 2 * rad, rng)
        return [
            Handle("knob", (edge_x - rad, y - rad, edge_x + rad, y + rad), rng.uniform(0.02, 0.03))
        ]
    if kind == "grip":
        length = min(rng.uniform(0.12, 0.25), 0.6 * (y1 - y0))
        thick = rng.uniform(0.015, 0.025)
        y = _door_y(c, layout, length, rng)
        rect = (edge_x - thick / 2, y - length / 2, edge_x + thick / 2, y + length / 2)
        return [Handle("grip", rect, rng.uniform(0.008, 0.014))]
    length = min(rng.uniform(0.1, 0.35), 0.5 * (y1 - y0))
    thick = rng.uniform(0.01, 0.02)
    if kind == "cup":
        length, thick = min(0.12, 0.5 * (y1 - y0)), rng.uniform(0.025, 0.035)
    horizontal = kind == "bar" and (y1 - y0) < 0.35 and rng.random() < 0.5
    y = _door_y(c, layout, thick if horizontal else length, rng)
    if horizontal:
        hx = np.clip(edge_x, x0 + length / 2 + 0.01, x1 - length / 2 - 0.01)
        rect = (hx - length / 2, y - thick / 2, hx + length / 2, y + thick / 2)
    else:
        rect = (edge_x - thick / 2, y - length / 2, edge_x + thick / 2, y + length / 2)
    return [Handle(kind, rect, rng.uniform(0.015, 0.035))]


def _drawer_handle(c: Cell, kind: str, rng: np.random.Generator) -> list[Handle]:
    assert c.front is not None
    x0, y0, x1, y1 = c.front
    w, h = x1 - x0, y1 - y0
    cx = (x0 + x1) / 2
    cy = y0 + 0.045 if h > 0.28 and rng.random() < 0.35 else (y0 + y1) / 2
    if kind == "grip":  # a finger groove cut along the top edge
        gw = w * rng.uniform(0.4, 0.95)
        gh = min(rng.uniform(0.018, 0.03), 0.25 * h)
        return [Handle("grip", (cx - gw / 2, y0, cx + gw / 2, y0 + gh), rng.uniform(0.008, 0.014))]
    if kind == "knob":
        rad = rng.uniform(0.012, min(0.022, 0.2 * h))
        xs = [x0 + w / 4, x1 - w / 4] if w > 0.8 else [cx]
        return [
            Handle("knob", (x - rad, cy - rad, x + rad, cy + rad), rng.uniform(0.02, 0.03))
            for x in xs
        ]
    if kind == "cup":
        cw, ch = rng.uniform(0.07, 0.11), min(rng.uniform(0.025, 0.04), 0.3 * h)
        return [Handle("cup", (cx - cw / 2, cy - ch / 2, cx + cw / 2, cy + ch / 2), 0.015)]
    length = min(rng.uniform(0.1, 0.45), 0.6 * w)
    thick = min(rng.uniform(0.01, 0.02), 0.2 * h)
    return [
        Handle(
            "bar",
            (cx - length / 2, cy - thick / 2, cx + length / 2, cy + thick / 2),
            rng.uniform(0.015, 0.035),
        )
    ]


def _flap_handle(c: Cell, kind: str, rng: np.random.Generator) -> list[Handle]:
    """A flap's handle: centred along its free edge (the bottom of a flap hinged at the
    top, the top of one hinged at the bottom), lying along it."""
    assert c.front is not None
    x0, y0, x1, y1 = c.front
    w, h = x1 - x0, y1 - y0
    inset = min(rng.uniform(0.025, 0.05), 0.25 * h)
    cy = y1 - inset if c.hinge == "T" else y0 + inset
    cx = (x0 + x1) / 2
    if kind == "knob":
        rad = rng.uniform(0.012, min(0.02, 0.2 * h))
        return [Handle("knob", (cx - rad, cy - rad, cx + rad, cy + rad), rng.uniform(0.02, 0.03))]
    if kind == "edge":
        return [_edge(c, rng)]
    if kind in ("grip", "cup"):
        gw, gh = min(rng.uniform(0.1, 0.2), 0.6 * w), min(rng.uniform(0.02, 0.03), 0.25 * h)
        return [Handle(kind, (cx - gw / 2, cy - gh / 2, cx + gw / 2, cy + gh / 2), 0.012)]
    length = min(rng.uniform(0.15, 0.5), 0.7 * w)
    thick = min(rng.uniform(0.01, 0.02), 0.2 * h)
    return [Handle("bar", (cx - length / 2, cy - thick / 2, cx + length / 2, cy + thick / 2),
                   rng.uniform(0.015, 0.035))]  # fmt: skip


def _edge(c: Cell, rng: np.random.Generator) -> Handle:
    """An edge profile (a J-pull): a metal lip along the free edge -- the top of a drawer,
    the opening side of a side-hung door, the free edge of a flap."""
    assert c.front is not None
    x0, y0, x1, y1 = c.front
    thick = rng.uniform(0.012, 0.02)
    if c.kind == "door" and c.hinge in ("L", "R"):
        length = (y1 - y0) * rng.uniform(0.3, 1.0)
        ym = (y0 + y1) / 2
        x = x1 - thick if c.hinge == "L" else x0
        return Handle("edge", (x, ym - length / 2, x + thick, ym + length / 2), 0.005)
    length = (x1 - x0) * rng.uniform(0.5, 1.0)
    xm = (x0 + x1) / 2
    y = y1 - thick if c.hinge == "T" else y0
    return Handle("edge", (xm - length / 2, y, xm + length / 2, y + thick), 0.005)


def place_handles(layout: Layout, rng: np.random.Generator, mix: Mix | None = None) -> None:
    """One handle kind per furniture (sometimes a second one for drawers), as real ranges
    do; from the mix's shares when given (then flaps and edge profiles too)."""
    if mix is not None:
        door_kind = str(rng.choice(list(mix.handles), p=_norm(mix.handles)))
        drawer_kind = door_kind
        if rng.random() < 0.3:
            drawer_kind = str(rng.choice(list(mix.handles), p=_norm(mix.handles)))
        layout.styles["handles"] = door_kind
        for c in layout.cells:
            kind = door_kind if c.kind == "door" else drawer_kind
            if c.kind == "shelf" or kind == "none":
                continue
            if c.kind == "door" and c.hinge in ("T", "B"):
                c.handles = _flap_handle(c, kind, rng)
            elif kind == "edge":
                c.handles = [_edge(c, rng)]
            elif c.kind == "door":
                c.handles = _door_handle(c, layout, "bar" if kind == "cup" else kind, rng)
            else:
                c.handles = _drawer_handle(c, kind, rng)
        return
    p = [0.38, 0.18, 0.06, 0.18, 0.2]
    door_kind = str(rng.choice(KINDS, p=p))
    drawer_kind = door_kind if rng.random() < 0.6 else str(rng.choice(KINDS, p=p))
    if door_kind == "cup":
        door_kind = "bar"
    for c in layout.cells:
        if c.kind == "door" and door_kind != "none":
            c.handles = _door_handle(c, layout, door_kind, rng)
        elif c.kind == "drawer" and drawer_kind != "none":
            c.handles = _drawer_handle(c, drawer_kind, rng)
