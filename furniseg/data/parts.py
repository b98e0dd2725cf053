"""The parts of a furniture layout, in metres: the carcass, its cells (door, drawer, shelf)
and their handles (``layout`` makes them, ``handles`` places the handles, ``scene`` builds
the surfaces)."""

from __future__ import annotations

from dataclasses import dataclass, field

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1
Sides = tuple[
    float, float, float, float
]  # thickness of the neighbouring strip: left, top, right, bottom


@dataclass
class Handle:
    kind: str  # bar, knob, cup, grip, edge (a J-pull profile along the free edge)
    rect: Rect
    proud: float  # how far it stands out of the front (grip: how deep it is cut in)


@dataclass
class Cell:
    kind: str  # door, drawer, shelf
    rect: Rect  # opening in the carcass face
    sides: Sides
    front: Rect | None = None  # visible front of a door or drawer
    hinge: str = ""  # doors: "L", "R" (side-hung) or "T", "B" (flaps hinged at the top or bottom)
    style: str = "flat"  # classic: flat, shaker, glass; mixes: furniseg.data.styles.FRONTS
    handles: list[Handle] = field(default_factory=list)


@dataclass
class Layout:
    archetype: str
    W: float
    H: float
    D: float
    base: str  # plinth, legs, none
    base_h: float
    overlay: bool  # fronts cover the carcass edges (True) or sit inside the openings
    front_t: float  # front board thickness (how far fronts stand proud)
    gap: float
    t_side: float
    strips: list[Rect]
    cells: list[Cell]
    # the piece's construction styles when built from a mix (furniseg/data/styles.py):
    # "doors", "drawers" (front styles), "construction", "handles"; empty: classic
    styles: dict[str, str] = field(default_factory=dict)
