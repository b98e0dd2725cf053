from __future__ import annotations

import numpy as np
import pytest
from handmade import class_accuracy, no_depth, random_fronts, without_depth

from furniseg.core.registry import WEIGHTING
from furniseg.plugins.weighting.features import depth_shape_features, front_plane_depth


@pytest.fixture(scope="module")
def fronts():
    return random_fronts(24, seed=1)


@pytest.mark.parametrize("use_depth", [False, True])
def test_shape_only_learns_and_sums_to_one(fronts, use_depth):
    model = WEIGHTING.build({"name": "shape_only"}, use_depth=use_depth)
    train, test = fronts[:18], fronts[18:]
    if not use_depth:
        train, test = [no_depth(f) for f in train], [no_depth(f) for f in test]
    model.fit(train)
    pool = model.weigh(test[0], test[0].gt_boxes)
    assert pool.probs.shape == (len(test[0].gt_boxes), 3)
    np.testing.assert_allclose(pool.probs.sum(1), 1.0, atol=1e-9)
    assert np.isfinite(pool.probs).all()
    assert set(pool.factors) >= {"shape", "prior"}
    acc = class_accuracy(model, test)
    # shelves and drawers share their shape here: only depth separates them
    assert acc[0] > 0.9
    if use_depth:
        assert acc.min() > 0.95


def test_shape_only_handles_no_boxes_and_untrained(fronts):
    model = WEIGHTING.build({"name": "shape_only"}, use_depth=False)
    pool = model.weigh(fronts[0], np.zeros((0, 4)))
    assert pool.probs.shape == (0, 3)
    pool = model.weigh(fronts[0], fronts[0].gt_boxes)
    np.testing.assert_allclose(pool.probs, 1 / 3)
    model.fit([without_depth(f) for f in fronts[:10]])
    assert model.weigh(fronts[0], np.zeros((0, 4))).probs.shape == (0, 3)


def test_missing_depth_gives_no_nan():
    depth = np.zeros((100, 150), dtype=np.float32)
    boxes = np.array([[0, 0, 150, 100], [10, 10, 20, 20], [140, 90, 150, 100], [5, 5, 5.5, 5.5]])
    assert front_plane_depth(depth) == 0.0
    assert np.isfinite(depth_shape_features(boxes, depth)).all()
    depth[:50] = 1.2  # half the front read, the other half missing
    depth[::3, ::3] = 0.0
    feats = depth_shape_features(boxes, depth)
    assert np.isfinite(feats).all()
    np.testing.assert_allclose(feats[2], 0.0)  # no readings inside: on the front plane


def test_recess_is_deeper(fronts):
    f = fronts[0]
    feats = depth_shape_features(f.gt_boxes, f.depth)
    shelf = f.gt_labels == 2
    if shelf.any() and (~shelf).any():
        assert feats[shelf, 0].min() > 0.2 > feats[~shelf, 0].max()
