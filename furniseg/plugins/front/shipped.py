"""The line quads' scorers shipped with furniseg (``scorers/*.npz``), for a ``front=auto``
finder that has fitted none: built by ``python -m furniseg.plugins.front.pretrained``."""

from __future__ import annotations

from functools import lru_cache
from importlib.resources import files
from pathlib import Path

import numpy as np


def path(depth: bool) -> Path:
    """Where the shipped scorer for colour with depth (or without) is."""
    return Path(str(files("furniseg") / "plugins" / "front" / "scorers")) / (
        "scorer_rgbd.npz" if depth else "scorer_rgb.npz"
    )


@lru_cache(maxsize=2)
def load(depth: bool) -> dict[str, np.ndarray] | None:
    """The shipped scorer (flattened trees) for colour with depth or without; None when the
    file is missing."""
    p = path(depth)
    if not p.is_file():
        return None
    with np.load(p) as z:
        return {k: z[k] for k in z.files}
