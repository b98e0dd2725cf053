"""``refine=snap``: a selected box's sides go onto the element's face, not the gap around it."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core.registry import REFINE
from furniseg.core.types import Front
from furniseg.plugins.refine.snap import edge_gradients, snap_sides


def _front(gray: np.ndarray) -> Front:
    rgb = np.repeat(gray[:, :, None], 3, axis=2).astype(np.uint8)
    return Front(sample_id=0, rgb=rgb, depth=None, H=np.eye(3))


def _two_gap_scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A 240 x 200 front: an element's face (x 50-150, y 40-160) inside a 3 px dark gap, the
    carcass lighter than the gap around it, a little sensor noise."""
    g = np.full((200, 240), 200.0)
    g[37:163, 47:153] = 60.0  # the gap ...
    g[40:160, 50:150] = 170.0  # ... and the face inside it
    g += rng.normal(0, 2.0, g.shape)
    return np.clip(g, 0, 255), np.array([50.0, 40.0, 150.0, 160.0])


def test_sides_move_from_the_gap_onto_the_face():
    face_gray, face = _two_gap_scene(np.random.default_rng(0))
    snap = REFINE.build({"name": "snap"}, where="refine")
    # the selection's box on the gap's outer border, and one a little inside the face
    boxes = np.array([[47.0, 37.0, 153.0, 163.0], [51.5, 41.0, 148.5, 159.0]])
    out = snap.refine(_front(face_gray), boxes, np.array([0, 1]))
    assert out.shape == boxes.shape
    np.testing.assert_allclose(out[0], face, atol=0.6)
    np.testing.assert_allclose(out[1], face, atol=0.6)


def test_a_side_without_an_edge_stays_and_none_changes_nothing():
    flat = np.full((120, 160), 128.0)
    flat[:, 100:] = 40.0  # one strong vertical edge at x = 100, nothing else
    boxes = np.array([[20.0, 20.0, 98.0, 90.0]])
    out = REFINE.build({"name": "snap"}, where="refine").refine(_front(flat), boxes, np.array([0]))
    assert out[0, :3].tolist() == pytest.approx([20.0, 20.0, 100.0], abs=0.6)
    assert out[0, 3] == 90.0  # no edge near the bottom side: it stays
    kept = REFINE.build({"name": "none"}, where="refine").refine(_front(flat), boxes, np.array([0]))
    assert kept is boxes
    empty = np.zeros((0, 4))
    assert REFINE.build({"name": "snap"}, where="refine").refine(
        _front(flat), empty, empty
    ).shape == (
        0,
        4,
    )


def test_two_neighbours_split_by_one_gap_each_keep_their_own_face():
    """Two fronts (x 20-89 and 92-170) with a 3 px gap between them: a box over the gap on
    either side comes back on its own front's face, and a box on its face stays there."""
    img = np.full((160, 200), 120.0)
    img[27:123, 17:173] = 30.0  # the gaps
    img[30:120, 20:89] = 200.0
    img[30:120, 92:170] = 200.0
    gx, gy = edge_gradients(img.astype(np.uint8))
    loose = np.array([[17.0, 27.0, 91.0, 123.0], [90.0, 28.0, 172.0, 122.0]])
    got = snap_sides(loose, gx, gy)
    np.testing.assert_allclose(got, [[20, 30, 89, 120], [92, 30, 170, 120]], atol=1.0)
    np.testing.assert_allclose(snap_sides(got, gx, gy), got, atol=1.0)
