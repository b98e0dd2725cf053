"""edges=forest: learns borders, respects the depth switch, stays small."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from edge_quality import edge_f1
from furniseg_toy.fronts import grid_layout, toy_front

from furniseg.core.registry import EDGES
from furniseg.core.types import Front
from furniseg.plugins.edges.features import gather

SMALL = {"name": "forest", "n_estimators": 8, "max_depth": 12, "samples_per_image": 600}


def _fronts(n, seed, with_depth=True):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        cols = [
            list(rng.uniform(0.5, 2, size=rng.integers(1, 4))) for _ in range(rng.integers(1, 4))
        ]
        w, h = 320, int(rng.integers(200, 320))
        boxes, labels = grid_layout(w, h, cols)
        out.append(
            toy_front(
                boxes,
                labels,
                w,
                h,
                seed=seed * 100 + i,
                texture=float(rng.uniform(0, 25)),
                noise=float(rng.uniform(2, 8)),
                contrast=float(rng.uniform(0.4, 1.0)),
                with_depth=with_depth,
            )
        )
    return out


class _Unreadable:
    """Stands in for a depth map that must not be touched."""

    def __getattr__(self, name):
        raise AssertionError(f"depth was read ({name})")

    def __array__(self, *args, **kwargs):
        raise AssertionError("depth was read (__array__)")


@pytest.fixture(scope="module")
def train():
    return _fronts(8, 1)


def test_forest_beats_chance_and_is_small(train):
    det = EDGES.build(dict(SMALL, with_canny=False)).fit(train)
    f1 = [edge_f1(det.detect(f).binary, f.gt_boxes, (f.height, f.width)) for f in _fronts(3, 2)]
    assert np.mean(f1) > 0.6
    assert len(pickle.dumps(det.get_state())) < 50e6
    em = det.detect(train[0])
    assert em.strength.dtype == np.float32 and 0 <= em.strength.min() and em.strength.max() <= 1
    assert em.binary[0].all() and "forest" in em.layers and "canny" not in em.layers


def test_depth_off_never_trains_nor_reads_depth(train):
    poisoned = [
        Front(f.sample_id, f.rgb, _Unreadable(), f.H, f.gt_boxes, f.gt_labels) for f in train
    ]
    det = EDGES.build(SMALL, use_depth=False).fit(poisoned)  # would raise on any read
    assert set(det.forests_) == {"rgb"}
    assert "depth" not in str(sorted(det.get_state()["forests_"]))
    em = det.detect(poisoned[0])
    assert "depth" not in em.layers
    # the same answer as on a front without any depth at all
    plain = Front(train[0].sample_id, train[0].rgb, None, np.eye(3), train[0].gt_boxes)
    np.testing.assert_array_equal(em.binary, det.detect(plain).binary)


def test_depth_on_trains_both_and_fuses(train):
    det = EDGES.build(SMALL, use_depth=True).fit(train)
    assert set(det.forests_) == {"rgb", "depth"}
    em = det.detect(train[1])
    assert {"rgb", "depth", "canny", "forest"} <= set(em.layers)
    # OR fusion: every thresholded RGB-only edge is still an edge
    assert np.all(em.strength >= em.layers["rgb"] - 1e-6)
    assert np.all(em.strength >= em.layers["depth"] - 1e-6)


def test_fit_without_ground_truth_is_an_input_error():
    from furniseg.core.errors import InputError

    f = _fronts(1, 3)[0]
    empty = Front(f.sample_id, f.rgb, None, f.H)
    with pytest.raises(InputError, match="edges=forest"):
        EDGES.build(SMALL).fit([empty])


def test_the_forest_does_not_depend_on_n_jobs(train):
    """The fronts' filters run in threads with n_jobs > 1; the training pixels are drawn in
    the fronts' order either way, so the trees are the same (a front without boxes in the
    middle is skipped by both)."""
    f = train[2]
    fronts = [*train[:2], Front(f.sample_id, f.rgb, f.depth, f.H), *train[3:]]
    one = EDGES.build(SMALL, use_depth=True, n_jobs=1).fit(fronts)
    two = EDGES.build(SMALL, use_depth=True, n_jobs=2).fit(fronts)
    for front in (train[0], train[2]):
        np.testing.assert_array_equal(one.detect(front).strength, two.detect(front).strength)


def test_fit_from_takes_tree_i_from_part_i_mod_k(train):
    """``merge_held_out``: the forest made of two half forests holds their trees, tree i
    from half i mod 2 (distinct seed slots), and scores as the mean of those trees; off, or
    given parts of another configuration, it changes nothing and says so."""
    cfg = dict(SMALL, n_estimators=5, merge_held_out=True)
    halves = [EDGES.build(cfg, use_depth=True).fit(train[k::2]) for k in (0, 1)]
    det = EDGES.build(cfg, use_depth=True)
    assert det.fit_from(halves)
    for ch in ("rgb", "depth"):
        trees = det.forests_[ch].estimators_
        assert len(trees) == 5
        assert all(t is halves[i % 2].forests_[ch].estimators_[i] for i, t in enumerate(trees))
    front = _fronts(1, 5)[0]
    got = det.detect(front).layers["rgb"]
    maps, cand = det._candidate_maps(front, det._channels()[0])
    x = gather(maps, cand)
    want = np.mean([t.predict_proba(x)[:, 1] for t in det.forests_["rgb"].estimators_], axis=0)
    np.testing.assert_allclose(got.ravel()[cand], want, rtol=1e-6)
    # the halves themselves are untouched
    assert all(len(h.forests_["rgb"].estimators_) == 5 for h in halves)
    off = EDGES.build(dict(cfg, merge_held_out=False), use_depth=True)
    assert not off.fit_from(halves) and not hasattr(off, "forests_")
    other = EDGES.build(dict(cfg, max_depth=6), use_depth=True)
    assert not other.fit_from(halves) and not hasattr(other, "forests_")
    before = det.forests_
    rgb_only = EDGES.build(cfg, use_depth=False).fit(train[:4])
    assert not det.fit_from([rgb_only, rgb_only])  # depth off: another configuration
    assert det.forests_ is before
