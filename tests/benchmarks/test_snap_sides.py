"""snap_sides.py's rule: a box drawn over the gap around a front comes back on the front's face."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))
from snap_sides import gradients, snapped  # noqa: E402


def _front() -> np.ndarray:
    """Two fronts (x 20-89 and 92-170, y 30-120) with a 3 px dark gap between them and
    around them, on a mid-grey carcass."""
    img = np.full((160, 200), 120, np.uint8)
    img[27:123, 17:173] = 30  # the gaps
    img[30:120, 20:89] = 200
    img[30:120, 92:170] = 200
    return img


def test_a_box_over_the_gaps_moves_onto_the_face() -> None:
    gx, gy = gradients(_front())
    loose = np.array([[17.0, 27.0, 91.0, 123.0], [90.0, 28.0, 172.0, 122.0]])
    got = snapped(loose, gx, gy, reach=0.05, max_px=8, min_edge=0.1)
    np.testing.assert_allclose(got, [[20, 30, 89, 120], [92, 30, 170, 120]], atol=1.0)
    # a box already on the faces stays there
    again = snapped(got, gx, gy, reach=0.05, max_px=8, min_edge=0.1)
    np.testing.assert_allclose(again, got, atol=1.0)


def test_a_side_on_a_flat_panel_stays() -> None:
    flat = np.full((100, 100), 128, np.uint8)
    gx, gy = gradients(flat)
    box = np.array([[20.0, 20.0, 80.0, 80.0]])
    np.testing.assert_array_equal(snapped(box, gx, gy, 0.05, 8, 0.1), box)
