"""Objectness: whole elements score above their fragments and merges (hand-drawn fronts)."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core.registry import WEIGHTING
from furniseg.plugins.weighting.objectness import (
    ObjectnessModel,
    heuristic_objectness,
    negative_boxes,
    objectness_features,
)
from tests.plugins.weighting.handmade import random_fronts, without_depth


def confusions(front):
    """For each true box: its left half (a fragment with a cut side) and, where it has a
    right neighbour touching it, their union (a merge)."""
    gt = front.gt_boxes
    frags = np.array([[x0, y0, (x0 + x1) / 2, y1] for x0, y0, x1, y1 in gt])
    merges = []
    for a in gt:
        for b in gt:
            if abs(b[0] - a[2]) < 1 and abs(b[1] - a[1]) < 1 and abs(b[3] - a[3]) < 1:
                merges.append([a[0], a[1], b[2], b[3]])
    return frags, np.asarray(merges).reshape(-1, 4)


def test_heuristic_prefers_true_boxes_to_fragments_and_merges():
    wins_f = wins_m = total_f = total_m = 0
    for f in random_fronts(4, seed=3):
        frags, merges = confusions(f)
        o_true = heuristic_objectness(objectness_features(f, f.gt_boxes))
        o_frag = heuristic_objectness(objectness_features(f, frags))
        wins_f += int((o_true > o_frag).sum())
        total_f += len(frags)
        if len(merges):
            o_merge = heuristic_objectness(objectness_features(f, merges))
            wins_m += int((np.median(o_true) > o_merge).sum())
            total_m += len(merges)
    assert wins_f >= 0.9 * total_f
    assert total_m > 0 and wins_m >= 0.9 * total_m


@pytest.mark.parametrize("depth", [False, True])
def test_learned_model_separates_held_out_confusions(depth):
    train = random_fronts(6, seed=0)
    test = random_fronts(3, seed=1)
    if not depth:
        train, test = [without_depth(f) for f in train], [without_depth(f) for f in test]
    model = ObjectnessModel(use_depth=depth).fit(train)
    assert model.clf_ is not None
    rng = np.random.default_rng(5)
    pos, neg = [], []
    for f in test:
        pos.append(model.predict(f, f.gt_boxes))
        neg.append(model.predict(f, negative_boxes(f.gt_boxes, (f.height, f.width), rng)))
    pos, neg = np.concatenate(pos), np.concatenate(neg)
    assert ((0 <= pos) & (pos <= 1)).all() and ((0 <= neg) & (neg <= 1)).all()
    # ranking quality (AUC) of true boxes over their confusions
    auc = (pos[:, None] > neg[None, :]).mean()
    assert auc > 0.85
    assert np.median(pos) > 0.6 > np.median(neg)


def test_features_never_read_depth_when_off_and_handle_empty_and_edge_boxes():
    f = without_depth(random_fronts(1, seed=2)[0])
    assert objectness_features(f, np.zeros((0, 4))).shape == (0, 5)
    odd = np.array([[0, 0, f.width, f.height], [f.width - 3, 0, f.width, 5], [10, 10, 11, 11]])
    feats = objectness_features(f, odd, use_depth=True)  # depth is None: image cues only
    assert feats.shape == (3, 5) and np.isfinite(feats).all()


@pytest.mark.parametrize("name", ["shape_only", "codebook_svm"])
def test_weightings_provide_objectness_and_can_switch_it_off(name):
    fronts = [without_depth(f) for f in random_fronts(5, seed=4)]
    extra = {"restarts": 1, "iterations": 20, "inner_folds": 2} if name == "codebook_svm" else {}
    on = WEIGHTING.build({"name": name, **extra}).fit(fronts[:4])
    pool = on.weigh(fronts[4], fronts[4].gt_boxes)
    assert pool.objectness is not None and pool.objectness.shape == (len(pool),)
    off = WEIGHTING.build({"name": name, "objectness": False, **extra}).fit(fronts[:4])
    assert off.weigh(fronts[4], fronts[4].gt_boxes).objectness is None
