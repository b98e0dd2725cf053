"""repeat: the same-size twin of a found drawer is proposed across a lineless border."""

from __future__ import annotations

import numpy as np

from furniseg.core.registry import AUGMENT
from furniseg.core.types import EdgeMap, ProposalPool
from furniseg.ops.boxes import max_iou
from furniseg.plugins.augment.repeat import repeat_boxes
from furniseg.plugins.augment.split_merge import edge_histograms


def _outline(b: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> None:
    b[y0, x0:x1] = b[y1 - 1, x0:x1] = True
    b[y0:y1, x0] = b[y0:y1, x1 - 1] = True


def _stack(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Three equal drawers; the border between the 2nd and 3rd drawer shows no edge."""
    b = np.zeros((h, w), bool)
    _outline(b, 0, 0, w, h)
    b[60:240, 100] = b[60:240, 299] = True  # the stack's sides
    b[60, 100:300] = b[120, 100:300] = b[239, 100:300] = True  # no line at y = 180
    drawers = np.array([[100, 60, 300, 120], [100, 120, 300, 180], [100, 180, 300, 240]], float)
    return b, drawers


def test_twin_of_found_drawer_is_proposed():
    h, w = 300, 400
    b, drawers = _stack(h, w)
    pool = ProposalPool(boxes=np.array([[0, 0, w, h], drawers[0]], float), n_initial=2)
    pool.origin = np.array(["front", "lines"])
    aug = AUGMENT.build({"name": "split_merge", "split": False, "merge": False})
    out = aug.augment(None, EdgeMap(b.astype(np.float32), b), pool)
    assert max_iou(drawers[1:2], out.boxes)[0] > 0.95  # one step down
    assert max_iou(drawers[2:3], out.boxes)[0] > 0.95  # two steps down
    assert set(out.origin[2:]) == {"repeat"}
    off = AUGMENT.build({"name": "split_merge", "split": False, "merge": False, "repeat": False})
    assert len(off.augment(None, EdgeMap(b.astype(np.float32), b), pool)) == 2


def test_twin_on_blank_surface_is_rejected():
    h, w = 300, 400
    b = np.zeros((h, w), bool)
    _outline(b, 0, 0, w, h)
    _outline(b, 100, 60, 300, 120)  # one lone drawer; below and beside it nothing
    rows, cols = edge_histograms(b, 0)
    twins = repeat_boxes(np.array([[100, 60, 300, 120]], float), rows, cols, (h, w), 2, 0.6)
    assert len(twins) == 0


def test_twins_stay_inside_the_front():
    h, w = 300, 400
    b = np.ones((h, w), bool)  # every side supported: only the front's extent limits
    rows, cols = edge_histograms(b, 0)
    twins = repeat_boxes(np.array([[0, 0, 150, 100]], float), rows, cols, (h, w), 3, 0.6)
    assert len(twins) == 3  # right x1, down x2; 3 x 150 > 400 and nothing left or above
    assert twins[:, [0, 1]].min() >= 0 and twins[:, 2].max() <= w and twins[:, 3].max() <= h
