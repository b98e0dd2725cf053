"""Construction styles of the generator: which fronts, handles, frames and shelf contents a
piece of furniture is built with, drawn per piece from a named *mix* (docs/dataset.md).

``styles=classic`` is the generator before styles existed, draw for draw (its figures stay
reproducible); ``styles=real`` mixes the constructions of real ranges. A *family* can be
left out of a mix (``leave_out``: its share goes to the rest) or made the only choice of its
kind (``only``), which is how the style-transfer protocol trains without a style and tests
on it (``benchmarks/bench_styles.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from furniseg.core.errors import ConfigError

FRONTS = ("slab", "shaker", "raised", "glass", "louvred", "grooved", "moulded")
HANDLES = ("bar", "knob", "cup", "grip", "edge", "none")
#: the families the style-transfer protocol leaves out in turn
FAMILIES = ("shaker", "raised", "glass", "face_frame", "bar", "filled")
#: what ``leave_out`` and ``only`` accept: any front style, handle kind, or these two
CHOICES = (*FRONTS, *HANDLES, "face_frame", "filled")


@dataclass(frozen=True)
class Mix:
    """Shares of the choices made once per piece of furniture."""

    fronts: dict[str, float] = field(default_factory=dict)  # door (and drawer) front style
    handles: dict[str, float] = field(default_factory=dict)  # handle kind
    face_frame: float = 0.0  # share of face-frame cabinets (stiles and rails between fronts)
    flaps: float = 0.0  # share of wide, short door openings made flaps hinged top or bottom
    filled: float = 0.0  # share of open compartments filled as people fill them
    hinges: float = 0.0  # share of pieces whose doors show their hinges
    cornice: float = 0.0  # share of tall pieces with a cornice on top
    gloss: float = 0.0  # share of pieces with lacquered, glossy fronts (specular highlights)
    pictures: float = 0.0  # share of rooms with framed pictures and sockets on the wall
    clutter: float = 0.0  # share of rooms with things on the floor in front of the piece
    side_panels: float = 0.0  # share of pieces with end panels beside the carcass
    sink: float = 0.0  # share of kitchen worktops with a sink rim and a tap
    name: str = ""


REAL = Mix(
    fronts={"slab": 0.3, "shaker": 0.2, "raised": 0.12, "glass": 0.1, "louvred": 0.06,
            "grooved": 0.1, "moulded": 0.12},
    handles={"bar": 0.4, "knob": 0.15, "cup": 0.08, "grip": 0.1, "edge": 0.12, "none": 0.15},
    face_frame=0.25,
    flaps=0.5,
    filled=0.7,
    hinges=0.2,
    cornice=0.4,
    gloss=0.2,
    pictures=0.5,
    clutter=0.3,
    side_panels=0.25,
    sink=0.5,
    name="real",
)  # fmt: skip
MIXES: dict[str, Mix | None] = {"classic": None, "real": REAL}


def _without(shares: dict[str, float], key: str) -> dict[str, float]:
    return {k: (0.0 if k == key else v) for k, v in shares.items()}


def _only(shares: dict[str, float], key: str) -> dict[str, float]:
    return {k: (1.0 if k == key else 0.0) for k in shares}


def resolve(styles: str, leave_out: str = "", only: str = "") -> Mix | None:
    """The mix a generator's ``styles``, ``leave_out`` and ``only`` parameters describe
    (None: the classic generator)."""
    if styles not in MIXES:
        raise ConfigError(f"styles: unknown mix {styles!r}; allowed: {', '.join(MIXES)}")
    mix = MIXES[styles]
    for key, fam in (("leave_out", leave_out), ("only", only)):
        if not fam:
            continue
        if fam not in CHOICES:
            raise ConfigError(f"{key}: unknown style {fam!r}; allowed: {', '.join(CHOICES)}")
        if mix is None:
            raise ConfigError(f"{key}: needs a mix with styles (styles=real), not styles=classic")
    if mix is None:
        return None
    if leave_out and leave_out == only:
        raise ConfigError(f"leave_out and only name the same family {only!r}")
    for fam, keep in ((leave_out, False), (only, True)):
        if not fam:
            continue
        if fam in FRONTS:
            mix = replace(mix, fronts=_only(mix.fronts, fam) if keep else _without(mix.fronts, fam))
        elif fam in HANDLES:
            shares = _only(mix.handles, fam) if keep else _without(mix.handles, fam)
            mix = replace(mix, handles=shares)
        elif fam == "face_frame":
            mix = replace(mix, face_frame=1.0 if keep else 0.0)
        else:  # filled
            mix = replace(mix, filled=1.0 if keep else 0.0)
    return mix
