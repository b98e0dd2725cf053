"""split_merge: a two-drawer stack splits into both drawers, two doors merge into a pair."""

from __future__ import annotations

import numpy as np

from furniseg.core.geometry import box_iou
from furniseg.core.registry import AUGMENT
from furniseg.core.types import EdgeMap, ProposalPool
from furniseg.ops.boxes import max_iou
from furniseg.plugins.augment.split_merge import histogram_peaks


def _edges(h, w, boxes):
    b = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in boxes:
        b[y0, x0:x1] = b[y1 - 1, x0:x1] = True
        b[y0:y1, x0] = b[y0:y1, x1 - 1] = True
    return EdgeMap(strength=b.astype(np.float32), binary=b)


def _pool(boxes):
    boxes = np.asarray(boxes, float)
    return ProposalPool(boxes=boxes, n_initial=len(boxes), origin=np.array(["lines"] * len(boxes)))


def test_split_of_two_drawer_stack_yields_both_drawers():
    h, w = 300, 400
    drawers = [(100, 50, 300, 150), (100, 150, 300, 250)]
    edges = _edges(h, w, [(0, 0, w, h), *drawers])
    pool = _pool([[0, 0, w, h], [100, 50, 300, 250]])  # only the stack was proposed
    out = AUGMENT.build({"name": "split_merge"}).augment(None, edges, pool)
    assert max_iou(np.array(drawers, float), out.boxes).min() > 0.95
    assert out.n_initial == 2 and set(out.origin[2:]) <= {"split", "merge"}
    assert "split" in set(out.origin)
    off = AUGMENT.build({"name": "split_merge", "split": False}).augment(None, edges, pool)
    assert max_iou(np.array(drawers, float), off.boxes).max() < 0.65


def test_no_split_where_the_histogram_has_no_edge():
    h, w = 300, 400
    edges = _edges(h, w, [(0, 0, w, h), (100, 50, 300, 250)])
    pool = _pool([[0, 0, w, h], [100, 50, 300, 250]])
    out = AUGMENT.build({"name": "split_merge", "merge": False}).augment(None, edges, pool)
    assert len(out) == 2


def test_merge_of_side_by_side_doors_yields_the_pair():
    h, w = 300, 400
    doors = np.array([[50, 20, 150, 280], [152, 22, 252, 279]], float)  # nearly equal heights
    pool = _pool(np.concatenate([[[0, 0, w, h]], doors]))
    edges = _edges(h, w, [(0, 0, w, h)])
    out = AUGMENT.build({"name": "split_merge", "split": False}).augment(None, edges, pool)
    pair = np.array([[50, 20, 252, 280]], float)
    assert max_iou(pair, out.boxes)[0] > 0.99
    assert out.origin[-1] == "merge"
    # doors of clearly different heights are not merged
    short = np.array([[50, 20, 150, 280], [152, 150, 252, 280]], float)
    out2 = AUGMENT.build({"name": "split_merge", "split": False}).augment(
        None, edges, _pool(np.concatenate([[[0, 0, w, h]], short]))
    )
    assert len(out2) == 3


def test_added_boxes_respect_the_iou_rule():
    h, w = 300, 400
    drawers = [(100, 50, 300, 150), (100, 150, 300, 250)]
    edges = _edges(h, w, [(0, 0, w, h), *drawers])
    pool = _pool([[0, 0, w, h], [100, 50, 300, 250], [100, 50, 300, 148]])
    out = AUGMENT.build({"name": "split_merge"}).augment(None, edges, pool)
    added = out.boxes[out.n_initial :]
    assert len(added) >= 1
    iou = box_iou(added, out.boxes[: out.n_initial])
    assert iou.max() <= 0.85
    # among themselves too
    if len(added) > 1:
        m = box_iou(added, added)
        np.fill_diagonal(m, 0)
        assert m.max() <= 0.85


def test_histogram_peaks():
    hist = np.array([0, 0.2, 0.9, 0.95, 0.9, 0.1, 0, 0, 1.0, 1.0, 0])
    assert histogram_peaks(hist, 0.8, 1).tolist() == [3, 8]


def _peaks_reference(hist, thr, radius):
    # the former numpy implementation: window maxima via a padded sliding view
    padded = np.pad(hist, radius, constant_values=-1.0)
    win = np.lib.stride_tricks.sliding_window_view(padded, 2 * radius + 1).max(axis=1)
    cand = np.flatnonzero((hist >= thr) & (hist >= win))
    if cand.size > 1:
        cand = cand[np.concatenate([[True], np.diff(cand) > radius])]
    return cand


def test_compiled_histogram_peaks_match_the_numpy_rule():
    rng = np.random.default_rng(0)
    for _ in range(300):
        n = int(rng.integers(1, 60))
        # few distinct levels: plenty of ties and plateaus
        hist = rng.integers(0, 5, n) / 4.0
        thr, radius = float(rng.choice([0.0, 0.5, 0.75])), int(rng.integers(0, 5))
        assert (
            histogram_peaks(hist, thr, radius).tolist()
            == _peaks_reference(hist, thr, radius).tolist()
        )
