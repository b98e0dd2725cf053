"""line_pairs on hand-drawn fronts: a known grid is fully proposed; blank borders are not."""

from __future__ import annotations

import numpy as np
import pytest
from furniseg_toy.fronts import grid_layout, toy_front

from furniseg.core.geometry import box_iou
from furniseg.core.registry import EDGES, LINES, PROPOSER
from furniseg.core.types import EdgeMap, Lines
from furniseg.ops.boxes import cluster_unique, max_iou
from furniseg.ops.images import near_edge_mask
from furniseg.plugins.proposer.line_pairs import crossing_fraction

W, H = 500, 350


def _pool(front):
    edges = EDGES.build({"name": "canny"}).detect(front)
    lines = LINES.build({"name": "hough"}).detect(front, edges)
    return PROPOSER.build({"name": "line_pairs"}).propose(front, edges, lines)


@pytest.mark.parametrize(
    "kw",
    [{}, {"texture": 20.0}, {"blur": 1.5, "noise": 8.0}, {"contrast": 0.3}],
    ids=["clean", "texture", "blur-noise", "low-contrast"],
)
def test_known_grid_every_module_in_pool(kw):
    boxes, labels = grid_layout(W, H, [[1, 1, 1], [2, 1], [1, 1, 1, 1]])
    front = toy_front(boxes, labels, W, H, seed=3, **kw)
    pool = _pool(front)
    assert max_iou(boxes, pool.boxes).min() > 0.9
    assert len(pool) < 1500
    # the whole front is always the first proposal
    np.testing.assert_allclose(pool.boxes[0], [0, 0, W, H])
    assert pool.origin[0] == "front" and pool.n_initial == len(pool)


def _frame_edges(h, w, boxes):
    binary = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in boxes:
        binary[y0, x0:x1] = binary[y1 - 1, x0:x1] = True
        binary[y0:y1, x0] = binary[y0:y1, x1 - 1] = True
    return EdgeMap(strength=binary.astype(np.float32), binary=binary)


def test_border_crossing_blank_region_is_rejected():
    h, w = 200, 300
    # two boxes sharing the row y=100; the right one's right side is missing below y=140
    edges = _frame_edges(h, w, [(0, 0, 300, 200), (50, 40, 150, 100), (150, 40, 250, 100)])
    edges.binary[40:100, 249] = False
    edges.binary[40:60, 249] = True
    lines = Lines(
        horizontal=np.array([0.0, 40.0, 99.5, 200.0]),
        vertical=np.array([0, 50, 149.5, 249.5, 300.0]),
    )
    strict = PROPOSER.build(
        {"name": "line_pairs", "rdt": 2, "min_size": 0.05, "min_border_fraction": 1.0}
    ).propose(None, edges, lines)
    good, bad = np.array([[50, 40, 149.5, 99.5]]), np.array([[149.5, 40, 249.5, 99.5]])
    assert max_iou(good, strict.boxes)[0] > 0.99
    assert max_iou(bad, strict.boxes)[0] < 0.65
    # a loose border fraction lets a side with a 2/3 gap in... only when asked to
    loose = PROPOSER.build(
        {"name": "line_pairs", "rdt": 2, "min_size": 0.05, "min_border_fraction": 0.3}
    ).propose(None, edges, lines)
    assert max_iou(bad, loose.boxes)[0] > 0.99


def test_min_size_and_spacing_rules():
    h, w = 200, 300
    edges = _frame_edges(h, w, [(0, 0, 300, 200)])
    edges.binary[:, :] = True  # every candidate is near an edge: only the rules reject
    lines = Lines(
        horizontal=np.array([0.0, 3.0, 100.0, 200.0]), vertical=np.array([0.0, 10.0, 300.0])
    )
    pool = PROPOSER.build({"name": "line_pairs", "min_size": 0.1}).propose(None, edges, lines)
    heights = pool.boxes[:, 3] - pool.boxes[:, 1]
    widths = pool.boxes[:, 2] - pool.boxes[:, 0]
    assert heights.min() >= 30 and widths.min() >= 30  # 0.1 x 300 px


def test_cluster_unique_merges_near_duplicates_only():
    boxes = np.array(
        [[0, 0, 100, 100], [0, 0, 100, 101], [0, 0, 50, 100], [0.5, 0, 100, 100]], float
    )
    keep = cluster_unique(boxes, 0.95)
    assert keep.tolist() == [0, 2]
    assert np.allclose(np.diag(box_iou(boxes, boxes)), 1.0)
    # a limit stops after that many representatives: the same first ones
    assert cluster_unique(boxes, 0.95, limit=1).tolist() == [0]
    assert cluster_unique(boxes, 0.95, limit=5).tolist() == [0, 2]


def test_crossing_fraction_marks_unions_not_elements():
    # two stacked drawers of one column: the column (their union) is cut by the shared border
    h, w = 200, 300
    edges = _frame_edges(h, w, [(0, 0, 300, 200), (50, 20, 150, 100), (50, 100, 150, 180)])
    near = near_edge_mask(edges.binary, 2)
    ys, xs = np.array([0.0, 20.0, 99.5, 179.5, 200.0]), np.array([0.0, 50.0, 149.5, 300.0])
    hp, vp = (np.array([1, 2, 1]), np.array([2, 3, 3])), (np.array([1]), np.array([2]))
    cut = crossing_fraction(near, ys, xs, hp, vp, margin=4.0)
    assert cut[0, 0] == 0.0 and cut[1, 0] == 0.0  # the drawers themselves
    assert cut[2, 0] > 0.95  # the column: the line at y=99.5 spans its whole width


def test_cross_rank_keeps_elements_before_unions_under_the_cap():
    h, w = 200, 300
    edges = _frame_edges(h, w, [(0, 0, 300, 200), (50, 20, 150, 100), (50, 100, 150, 180)])
    lines = Lines(
        horizontal=np.array([0.0, 20.0, 99.5, 179.5, 200.0]),
        vertical=np.array([0.0, 50.0, 149.5, 300.0]),
    )
    drawers = np.array([[50, 20, 149.5, 99.5], [50, 99.5, 149.5, 179.5]])
    cfg = {"name": "line_pairs", "rdt": 2, "min_size": 0.05, "max_proposals": 3}
    plain = PROPOSER.build(cfg | {"cross_max": 0.0}).propose(None, edges, lines)
    ranked = PROPOSER.build(cfg | {"cross_max": 0.9}).propose(None, edges, lines)
    assert len(plain) == len(ranked) == 3
    # larger-first ties let the union (the column) take a place; the cut rank does not
    assert max_iou(drawers, plain.boxes).min() < 0.65
    assert max_iou(drawers, ranked.boxes).min() > 0.99
