"""hough lines: real lines found at their position, border lines always present, capped."""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.core.registry import LINES
from furniseg.core.types import EdgeMap, Front


def _front(h, w):
    return Front(sample_id=0, rgb=np.zeros((h, w, 3), np.uint8), depth=None, H=np.eye(3))


def test_lines_at_edges_and_border():
    h, w = 300, 400
    b = np.zeros((h, w), bool)
    b[120, 50:350] = True  # long horizontal
    b[40:90, 200] = True  # short vertical segment (50 px)
    lines = LINES.build({"name": "hough"}).detect(_front(h, w), EdgeMap(b.astype(np.float32), b))
    assert lines.horizontal[0] == 0 and lines.horizontal[-1] == h
    assert lines.vertical[0] == 0 and lines.vertical[-1] == w
    assert np.abs(lines.horizontal - 120.5).min() <= 1.0
    assert np.abs(lines.vertical - 200.5).min() <= 1.0
    assert np.all(np.diff(lines.horizontal) > 0) and np.all(np.diff(lines.vertical) > 0)


def test_adaptive_threshold_caps_lines_and_keeps_strongest():
    h, w = 300, 400
    rng = np.random.default_rng(0)
    b = rng.random((h, w)) < 0.08  # clutter
    b[150, :] = True
    b[:, 77] = True
    for score in ("run", "count"):
        det = LINES.build({"name": "hough", "score": score, "max_lines": 10})
        lines = det.detect(_front(h, w), EdgeMap(b.astype(np.float32), b))
        n = len(lines.horizontal) + len(lines.vertical) - 4
        assert n <= 10
        assert np.abs(lines.horizontal - 150.5).min() <= 1.0
        assert np.abs(lines.vertical - 77.5).min() <= 1.0


def test_rotated_lines_are_not_axis_parallel():
    h, w = 300, 400
    m = np.zeros((h, w), np.uint8)
    cv2.line(m, (20, 20), (380, 280), 1, 1)  # a diagonal
    b = m > 0
    lines = LINES.build({"name": "hough"}).detect(_front(h, w), EdgeMap(b.astype(np.float32), b))
    assert len(lines.horizontal) == 2 and len(lines.vertical) == 2


def test_gap_line_only_border_gets_a_line_of_its_own_budget():
    """A border seen only in the ridge layer still gets a line, although texture in the
    main map fills the main budget."""
    h, w = 300, 400
    rng = np.random.default_rng(1)
    b = np.zeros((h, w), bool)
    for y in rng.choice(np.arange(20, 280), 30, replace=False):
        if abs(y - 200) > 5:
            b[y, 20:380] = True  # strong texture rows take the whole main budget
    ridge = np.zeros((h, w), bool)
    ridge[200, 60:340] = True
    em = EdgeMap(b.astype(np.float32), b, layers={"ridge": ridge})
    main_only = LINES.build({"name": "hough", "max_lines": 10, "extra_max_lines": 0})
    assert np.abs(main_only.detect(_front(h, w), em).horizontal - 200.5).min() > 3
    both = LINES.build({"name": "hough", "max_lines": 10, "extra_max_lines": 4})
    assert np.abs(both.detect(_front(h, w), em).horizontal - 200.5).min() <= 1.0
    # a layer the edge map lacks (depth off) is skipped, not an error
    LINES.build({"name": "hough", "extra_layers": ["depth_binary"]}).detect(_front(h, w), em)


def _dashed(h, w, gap):
    """A vertical border at x=150 drawn as 4-px dashes ``gap`` px apart, plus a solid
    horizontal line: noise, texture and thinning break faint borders up like this."""
    b = np.zeros((h, w), bool)
    for y in range(20, 280, 4 + gap):
        b[y : y + 4, 150] = True
    b[100, 30:370] = True
    return b


def test_dashed_border_is_a_line_when_the_gap_is_bridged():
    h, w = 300, 400
    b = _dashed(h, w, gap=6)  # 26 dashes over 260 px; longest 3-gap run: 4 px
    em = EdgeMap(b.astype(np.float32), b)
    wide = LINES.build({"name": "hough", "max_gap": 8}).detect(_front(h, w), em)
    assert np.abs(wide.vertical - 150.5).min() <= 1.0
    narrow = LINES.build({"name": "hough", "max_gap": 3}).detect(_front(h, w), em)
    assert np.abs(narrow.vertical - 150.5).min() > 3
    # the default bridges the acceptance test's own tolerance (2 x rdt = 8 px)
    default = LINES.build({"name": "hough"}).detect(_front(h, w), em)
    assert np.abs(default.vertical - 150.5).min() <= 1.0
    # scattered dots farther apart than the gap are still no line
    sparse = _dashed(h, w, gap=12)
    em2 = EdgeMap(sparse.astype(np.float32), sparse)
    assert (
        np.abs(LINES.build({"name": "hough"}).detect(_front(h, w), em2).vertical - 150.5).min() > 3
    )


def test_extra_layers_bridge_their_own_gap():
    h, w = 300, 400
    ridge = _dashed(h, w, gap=6)
    ridge[100, :] = False
    b = np.zeros((h, w), bool)
    em = EdgeMap(b.astype(np.float32), b, layers={"ridge": ridge})
    cfg = {"name": "hough", "max_gap": 3, "extra_layers": ["ridge"]}
    assert np.abs(LINES.build(cfg).detect(_front(h, w), em).vertical - 150.5).min() > 3
    cfg["extra_max_gap"] = 8
    assert np.abs(LINES.build(cfg).detect(_front(h, w), em).vertical - 150.5).min() <= 1.0


def test_voting_masks_are_what_detect_votes_on():
    """The main map (or ``layer``), then each configured extra layer present; none when the
    extra budget is 0; a float layer is thresholded at 0.5."""
    h, w = 300, 400
    b = np.zeros((h, w), bool)
    b[120, 50:350] = True
    ridge = np.zeros((h, w), np.float32)
    ridge[200, 60:340] = 0.7
    ridge[250, 60:340] = 0.3  # below the layer's threshold: not a vote
    em = EdgeMap(b.astype(np.float32), b, layers={"ridge": ridge})
    det = LINES.build({"name": "hough", "extra_layers": ["ridge", "depth_binary"]})
    main, extra = det.voting_masks(em)
    assert main is b and len(extra) == 1
    assert extra[0][200, 100] and not extra[0][250, 100]
    ys = det.detect(_front(h, w), em).horizontal
    assert np.abs(ys - 200.5).min() <= 1.0 and np.abs(ys - 250.5).min() > 3
    _, none = LINES.build({"name": "hough", "extra_max_lines": 0}).voting_masks(em)
    assert none == []
    # a probability layer as the main map votes where it is >= 0.5, as an extra layer does
    on_ridge = LINES.build({"name": "hough", "layer": "ridge", "extra_max_lines": 0})
    main_r, _ = on_ridge.voting_masks(em)
    assert main_r.dtype == bool and main_r[200, 100] and not main_r[250, 100]
    assert np.abs(on_ridge.detect(_front(h, w), em).horizontal - 200.5).min() <= 1.0
