"""The objectness stage: cues that separate elements from fragments and merges, a classifier
trained on pools, and the pipeline wiring (fit on real pools, weights carry the score)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from furniseg.app.config import compose
from furniseg.core.errors import ConfigError
from furniseg.core.pipeline import Pipeline
from furniseg.core.registry import DATA, OBJECTNESS
from furniseg.core.types import EdgeMap, Front
from furniseg.plugins.objectness.context import N_CONTEXT, N_REPEAT, context_cues
from furniseg.plugins.objectness.cues import (
    N_PER_MAP,
    edge_cues,
    geometry,
    map_cues,
)
from furniseg.plugins.objectness.learned import features, jittered

# the settings these small cases are made for: a single-fold stack on gradient cues (the
# YAML's defaults add edge, recess and handle cues and four parts)
SMALL = {"iou": 0.65, "parts": 2, "handles": False, "recess": False, "edge_cues": False}


def chest(seed: int, depth: bool = True) -> tuple[Front, np.ndarray, np.ndarray]:
    """A 2-column chest of three drawers each: panels separated by 4-px dark gaps, a
    handle bar in the upper middle of each drawer, mild noise. Returns the front, the true
    boxes and confusions (top halves cut at the handle, pairs merged across a gap)."""
    rng = np.random.default_rng(seed)
    h, w = 300, 400
    tone = rng.uniform(120, 200)
    img = np.full((h, w), tone, np.float32)
    dep = np.full((h, w), 1.5, np.float32)
    xs = [10, 200, 390]
    ys = [10, 103, 196, 290]
    gt, conf = [], []
    for c in range(2):
        for r in range(3):
            x0, x1, y0, y1 = xs[c], xs[c + 1], ys[r], ys[r + 1]
            gt.append([x0, y0, x1, y1])
            hy = y0 + int(0.35 * (y1 - y0))
            img[hy - 2 : hy + 2, x0 + 60 : x1 - 60] = tone - 70
            dep[hy - 2 : hy + 2, x0 + 60 : x1 - 60] = 1.47
            conf.append([x0, y0, x1, hy])  # fragment cut along the handle
    for x in xs:
        img[:, max(x - 2, 0) : x + 2] = tone - 60
        dep[:, max(x - 2, 0) : x + 2] = 1.52
    for y in ys:
        img[max(y - 2, 0) : y + 2, :] = tone - 60
        dep[max(y - 2, 0) : y + 2, :] = 1.52
    conf += [[10, 10, 200, 196], [10, 103, 390, 196]]  # merges across a gap
    img += rng.normal(0, 3, img.shape).astype(np.float32)
    rgb = np.repeat(np.clip(img, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
    front = Front(
        sample_id=seed,
        rgb=rgb,
        depth=dep if depth else None,
        H=np.eye(3),
        gt_boxes=np.asarray(gt, dtype=np.float64),
        gt_labels=np.ones(len(gt), dtype=np.int64),
    )
    return front, np.asarray(gt, dtype=np.float64), np.asarray(conf, dtype=np.float64)


def test_cues_separate_elements_from_fragments_and_merges():
    front, gt, conf = chest(0)
    c_gt = map_cues(front.gray, gt)
    c_frag = map_cues(front.gray, conf[:6])
    c_merge = map_cues(front.gray, conf[6:])
    # coverage (second block): the weakest side of a fragment is the handle's partial line
    assert c_gt[:, 7].min() > 0.8 > c_frag[:, 7].max()
    # interior crossing: a merge is crossed by a full-length gap, an element is not
    assert c_merge[:, 4:6].max(axis=1).min() > 0.7 > c_gt[:, 4:6].max(axis=1).max()


def propose_confusions(front: Front) -> tuple[None, np.ndarray]:
    """A pool of the chest's true boxes jittered by 2 px and its confusions."""
    _, gt, conf = chest(int(front.sample_id))
    return None, np.concatenate([gt + 2.0, conf])


def test_context_falls_back_to_one_stage_when_no_proposal_is_an_element():
    """Pools of confusions only: the second stage (real pools) has no positive, so the model
    is the single stage trained with the true boxes as positives -- not left untrained."""
    train = [chest(s)[0] for s in range(1, 5)]
    model = OBJECTNESS.build(
        {**SMALL, "name": "learned", "fit_images": 4, "iterations": 30}, use_depth=True
    )
    model.fit_pools(train, lambda f: (None, chest(int(f.sample_id))[2]))
    assert len(model.first_) == 1 and model.second_ is None
    front, gt, conf = chest(9)
    s = model.score(front, None, np.concatenate([gt, conf]))
    assert s[: len(gt)].min() > 0.5 > s[len(gt) :].max()


def test_context_cues_read_parents_children_twins_and_rivals():
    boxes = np.array(
        [
            [0, 0, 100, 100],  # 0: a whole element
            [0, 0, 100, 50],  # 1: its top half (a fragment)
            [0, 50, 100, 100],  # 2: its bottom half
            [1, 1, 100, 100],  # 3: a near-duplicate of 0
            [50, 0, 150, 100],  # 4: a shifted rival of 0
            [300, 0, 400, 100],  # 5: far away
        ],
        dtype=np.float64,
    )
    s = np.array([0.9, 0.2, 0.7, 0.6, 0.3, 0.4])
    c = context_cues(boxes, s)
    own, parent, child, twin, rival, cover, margin, above = c.T
    assert np.array_equal(own, s)
    assert parent[1] == parent[2] == 0.9 and parent[0] == 0.0  # halves sit in 0 (and 3)
    assert child[0] == 0.7 and cover[0] == pytest.approx(0.5)  # only the confident half
    assert twin[0] == 0.6 and twin[3] == 0.9 and twin[1] == 0.0
    assert rival[0] == 0.3 and rival[4] == 0.9 and rival[5] == 0.0
    assert margin[1] == pytest.approx(0.2 - 0.9)
    assert above[0] == 0.0 and above[3] == pytest.approx(np.log1p(2))  # 0 and the half 2
    assert np.array_equal(c[5, 1:6], np.zeros(5))
    with pytest.raises(ValueError, match="6 boxes but 2 scores"):
        context_cues(boxes, s[:2])


def test_repeats_are_aligned_same_size_neighbours():
    boxes = np.array(
        [
            [0, 0, 100, 40],  # 0: a drawer
            [0, 42, 100, 82],  # 1: the one below it, across a 2 px gap
            [0, 84, 100, 124],  # 2: and the next
            [0, 42, 100, 124],  # 3: 1 and 2 merged: twice the height, no repeat
            [30, 126, 130, 166],  # 4: the size of 0-2 below 2, but shifted sideways
            [102, 0, 202, 40],  # 5: beside 0, the same top and bottom
            [0, 140, 100, 180],  # 6: the size of 0-2 below 2, beyond the gap's reach
        ],
        dtype=np.float64,
    )
    s = np.array([0.9, 0.2, 0.8, 0.95, 0.7, 0.6, 0.99])
    c = context_cues(boxes, s, repeats=True)
    assert c.shape == (len(boxes), N_CONTEXT + N_REPEAT)
    assert np.array_equal(c[:, :N_CONTEXT], context_cues(boxes, s))  # the rest unchanged
    best, count = c[:, N_CONTEXT], np.expm1(c[:, N_CONTEXT + 1])
    assert best[1] == 0.9 and count[1] == pytest.approx(2)  # 0 above, 2 below
    assert best[0] == 0.6 and count[0] == pytest.approx(1)  # 1 below (0.2), 5 beside (0.6)
    assert best[2] == 0.2 and count[2] == pytest.approx(0)  # 4 is shifted, 6 too far
    assert best[3] == 0.0 and best[4] == 0.0 and best[6] == 0.0
    assert best[5] == 0.9


def test_depth_off_never_reads_depth():
    front, gt, _ = chest(0, depth=False)
    assert front.depth is None
    assert features(front, gt, use_depth=False).shape[0] == len(gt)


def test_missing_depth_readings_give_finite_features():
    front, gt, conf = chest(0)
    front.depth[::3, ::2] = 0.0
    assert np.isfinite(features(front, np.concatenate([gt, conf]), use_depth=True)).all()


def test_pipeline_fits_on_real_pools_and_weights_carry_the_score(small_dataset: Path):
    overrides = ["+energy=full", "data=coco", f"data.root={small_dataset}", "edges=canny",
                 "weighting=shape_only", "augment=none"]  # fmt: skip
    cfg = compose([*overrides, "objectness.fit_images=3", "objectness.iterations=20"])
    samples = DATA.build(cfg["data"]).load()
    pipe = Pipeline(cfg).fit(samples[:4])
    assert pipe.plugins["objectness"].second_ is not None
    front = pipe.front(samples[5])
    edges, boxes = pipe.proposals(front)
    weighted = pipe.weigh(front, edges, boxes)
    assert np.allclose(weighted.objectness, pipe.plugins["objectness"].score(front, edges, boxes))
    pred = pipe.predict(samples[5])
    assert np.allclose(pred.weighted.objectness, weighted.objectness)
    plain = Pipeline(compose([*overrides, "objectness=none"])).fit(samples[:4])
    assert plain.predict(samples[5]).weighted.objectness is None  # shape_only: objectness off


def test_depth_valleys_tell_a_gap_from_a_full_width_handle_bar():
    """A bar handle across a whole drawer is as strong a depth edge as the gaps around it,
    but it is nearer (a ridge), the gaps farther (valleys): only the signed cue sees it."""
    d = np.full((200, 300), 1.5, np.float32)
    for y in (10, 100):
        d[y - 2 : y + 2, :] = 1.52  # gaps above and below the drawer
    for x in (10, 290):
        d[:, x - 2 : x + 2] = 1.52  # gaps left and right
    d[40:44, 20:280] = 1.47  # full-width bar handle
    boxes = np.array([[10.0, 10.0, 290.0, 100.0], [10.0, 42.0, 290.0, 100.0]])  # drawer, cut
    cues = map_cues(d, boxes, valley_sign=1.0)
    weakest_gradient, weakest_valley = cues[:, 0], cues[:, 14]
    assert weakest_gradient[1] > 0.6 * weakest_gradient[0]  # unsigned: the cut looks whole
    assert weakest_valley[0] > 0.5 > 0.1 > weakest_valley[1]  # signed: it does not


def test_jittered_copy_changes_the_pixels_not_the_truth():
    front, gt, _ = chest(4, depth=True)
    front.depth[:5] = 0.0  # no readings stay no readings
    copy = jittered(front, np.random.default_rng(0))
    assert copy.rgb.shape == front.rgb.shape and copy.rgb.dtype == np.uint8
    assert np.abs(copy.rgb.astype(int) - front.rgb).mean() > 1.0
    assert np.array_equal(copy.gt_boxes, front.gt_boxes) and copy.H is front.H
    assert (copy.depth[:5] == 0).all() and (copy.depth >= 0).all()
    assert np.abs(copy.depth - front.depth)[copy.depth > 0].mean() < 0.01


def test_stack_parts_fit_each_first_stage_model_without_one_part():
    """``parts: 4``: four first-stage models, model j the one fitted on every image but
    those of part j (every 4th from j), on 3/4 of ``max_rows``; the score averages them."""
    from furniseg.plugins.objectness.learned import _proba

    train = [chest(s)[0] for s in range(1, 9)]
    cfg = {
        **SMALL,
        "name": "learned",
        "fit_images": 8,
        "iterations": 40,
        "parts": 4,
        "max_rows": 40,
    }
    model = OBJECTNESS.build(cfg, use_depth=True).fit_pools(train, propose_confusions)
    assert len(model.first_) == 4 and model.second_ is not None
    rows = [model._rows(f, *propose_confusions(f))[0] for f in train]
    front, gt, conf = chest(9)
    x = model._features(front, None, np.concatenate([gt, conf]))
    for j in range(4):
        rest = [r for i, r in enumerate(rows) if i % 4 != j]
        refit = model._fit([r[1] for r in rest], [r[2] for r in rest], 30)
        assert np.array_equal(_proba(refit, x), _proba(model.first_[j], x))
        other = model._fit([r[1] for r in rest], [r[2] for r in rest], 40)
        assert not np.array_equal(_proba(other, x), _proba(model.first_[j], x))  # rows matter
    boxes = np.concatenate([gt, conf])
    mean = np.mean([_proba(c, x) for c in model.first_], axis=0)
    second = _proba(model.second_, np.c_[x, context_cues(boxes, mean, model.repeats)])
    assert np.array_equal(model.score(front, None, boxes), second)
    halves = OBJECTNESS.build(cfg | {"parts": 2}, use_depth=True).fit_pools(
        train, propose_confusions
    )
    assert len(halves.first_) == 2
    # fewer training images than parts: as many parts as images, still stacked
    few = OBJECTNESS.build(cfg, use_depth=True).fit_pools(train[:3], propose_confusions)
    assert len(few.first_) == 3 and few.second_ is not None


def gap_edges(front: Front) -> EdgeMap:
    """A learned-looking edge map of ``chest``: probability 0.9 on its gaps, 0 elsewhere
    (the handle bars, which the gradient cues see as edges, are not borders)."""
    p = np.zeros((front.height, front.width), np.float32)
    gray = front.gray.astype(np.float32)
    p[gray < np.median(gray) - 40] = 0.9  # gaps and handles are dark ...
    _, gt, conf = chest(int(front.sample_id))
    for x0, y0, x1, y1 in gt.astype(int):  # ... but only the gaps lie on the borders
        p[y0 + 4 : y1 - 4, x0 + 4 : x1 - 4] = 0.0
    return EdgeMap(strength=p, binary=p > 0.5, layers={"rgb": p})


def test_edge_cues_read_the_learned_map_not_the_gradients():
    front, gt, conf = chest(0)
    cues = edge_cues(gap_edges(front), np.concatenate([gt, conf]))
    assert cues.shape == (len(gt) + len(conf), 2 * N_PER_MAP)
    c_gt, c_frag, c_merge = cues[: len(gt)], cues[len(gt) : len(gt) + 6], cues[len(gt) + 6 :]
    # coverage of the weakest side: a fragment's cut along the handle is no border here
    assert c_gt[:, 7].min() > 0.8 > 0.1 > c_frag[:, 7].max()
    assert c_merge[:, 4:6].max(axis=1).min() > 0.7 > c_gt[:, 4:6].max(axis=1).max()
    # without per-channel layers the fused strength is read
    plain = gap_edges(front)
    plain.layers = {}
    assert np.array_equal(edge_cues(plain, gt), edge_cues(gap_edges(front), gt))


def test_edge_cues_option_trains_on_and_scores_with_the_edge_map():
    train = [chest(s)[0] for s in range(1, 9)]
    cfg = {**SMALL, "name": "learned", "fit_images": 8, "iterations": 40, "edge_cues": True}
    model = OBJECTNESS.build(cfg, use_depth=True)
    model.fit_pools(train, lambda f: (gap_edges(f), propose_confusions(f)[1]))
    n_plain = features(train[0], train[0].gt_boxes, True).shape[1]
    assert model.first_[0].n_features_in_ == n_plain + 2 * N_PER_MAP
    front, gt, conf = chest(9)
    s = model.score(front, gap_edges(front), np.concatenate([gt, conf]))
    assert s[: len(gt)].min() > 0.5 > s[len(gt) :].max()
    with pytest.raises(ConfigError, match="objectness.edge_cues"):
        model.score(front, None, gt)


def _edge_sum(front: Front, edges: EdgeMap, boxes: np.ndarray) -> tuple[float, int]:
    return float(edges.strength.sum()), len(boxes)


def test_held_out_pools_come_from_edge_stages_that_never_saw_the_front(small_dataset: Path):
    from furniseg.core.pipeline import _Propose
    from furniseg.core.registry import EDGES

    cfg = compose(["+energy=full", "depth=on", "data=coco", f"data.root={small_dataset}",
                   "edges.n_estimators=4", "objectness=none", "n_jobs=1"])  # fmt: skip
    samples = DATA.build(cfg["data"]).load()
    pipe = Pipeline(cfg).fit(samples[:6])
    fronts = [pipe.front(s) for s in samples[:6]]
    propose = _Propose(pipe, fronts)
    own = propose.pools(fronts, _edge_sum)
    held = propose.pools(fronts, _edge_sum, held_out=True)
    assert own == [_edge_sum(f, *pipe.proposals(f)) for f in fronts]
    for k in (0, 1):  # each half's fronts get the edges of a stage fitted on the other half
        other = EDGES.build(cfg["edges"], use_depth=True, n_jobs=1).fit(fronts[1 - k :: 2])
        for i in range(k, 6, 2):
            assert held[i][0] == pytest.approx(float(other.detect(fronts[i]).strength.sum()))
    assert all(h[0] != o[0] for h, o in zip(held, own, strict=True))
    # another view of a training front (a photometric copy) gets the edge stage of its half
    view = jittered(fronts[3], np.random.default_rng(0))
    other = EDGES.build(cfg["edges"], use_depth=True, n_jobs=1).fit(fronts[0::2])
    [(got, _)] = propose.pools([view], _edge_sum, held_out=True)
    assert got == pytest.approx(float(other.detect(view).strength.sum()))
    # a front the pipeline was not trained on, and too few fronts, use the pipeline's edges
    new = pipe.front(samples[7])
    assert propose.pools([new], _edge_sum, held_out=True) == [_edge_sum(new, *pipe.proposals(new))]
    few = _Propose(pipe, fronts[:3])
    assert few.pools(fronts[:3], _edge_sum, held_out=True) == own[:3]


def test_pipeline_edges_made_of_the_held_out_halves_leave_training_unchanged(
    small_dataset: Path,
):
    """With the objectness's edge cues the pipeline fits the two held-out half edge stages
    first; with ``edges.merge_held_out`` its own forest is theirs (tree i from the stage of
    half i mod 2), none grown on all fronts. The objectness trains on the half stages' maps
    either way, so it is the same model; only the test fronts' edge map differs."""
    from furniseg.core.registry import EDGES

    base = ["+energy=full", "depth=on", "data=coco", f"data.root={small_dataset}",
            "edges.n_estimators=4", "objectness.fit_images=6", "objectness.iterations=20",
            "n_jobs=1"]  # fmt: skip
    everything = DATA.build(compose(base)["data"]).load()
    samples = everything[:6]
    merged = Pipeline(compose([*base, "edges.merge_held_out=true"])).fit(samples)
    grown = Pipeline(compose([*base, "edges.merge_held_out=false"])).fit(samples)
    fronts = [merged.front(s) for s in samples]
    cfg = compose(base)["edges"]
    halves = [EDGES.build(cfg, use_depth=True, n_jobs=1).fit(fronts[1 - k :: 2]) for k in (0, 1)]
    x = np.random.default_rng(0).normal(size=(50, halves[0].forests_["rgb"].n_features_in_))
    for i, tree in enumerate(merged.edges.forests_["rgb"].estimators_):
        want = halves[i % 2].forests_["rgb"].estimators_[i]
        np.testing.assert_array_equal(tree.predict_proba(x), want.predict_proba(x))
    assert len(merged.edges.forests_["depth"].estimators_) == 4
    front = merged.front(everything[7])
    xs = merged.objectness._features(front, *merged.proposals(front))
    assert len(merged.objectness.first_) == len(grown.objectness.first_) > 1
    for a, b in zip(merged.objectness.first_, grown.objectness.first_, strict=True):
        np.testing.assert_array_equal(a.predict_proba(xs), b.predict_proba(xs))
    assert not np.array_equal(
        merged.edges.detect(front).strength, grown.edges.detect(front).strength
    )


def test_shape_cues_full_scale_free_or_none():
    """``scale_free`` keeps the log aspect and the border distance, which do not change
    when the box and the front are scaled together, and drops how large the box is."""
    boxes = np.array([[10.0, 20.0, 110.0, 70.0], [0.0, 0.0, 40.0, 160.0]])
    full = geometry(boxes, (200, 300))
    assert full.shape == (2, 5)
    sf = geometry(boxes, (200, 300), "scale_free")
    assert sf.shape == (2, 2) and np.allclose(sf, full[:, [2, 4]])
    assert np.allclose(sf[0], [np.log(2.0), 10.0 / 300.0])  # the left side, 10 px of 300
    # a small box and its twice-as-large copy: the same scale-free row, different sizes
    small = np.array([[100.0, 50.0, 130.0, 80.0]])
    large = np.array([[100.0, 50.0, 160.0, 110.0]])
    assert np.allclose(geometry(small, (200, 300), "scale_free")[0, 0], 0.0)
    assert not np.allclose(geometry(small, (200, 300))[0, :2], geometry(large, (200, 300))[0, :2])
    assert geometry(boxes, (200, 300), "none").shape == (2, 0)
    with pytest.raises(ValueError, match="shape"):
        geometry(boxes, (200, 300), "sizes")
    front, gt, _ = chest(3, depth=True)
    n_full = features(front, gt, True).shape[1]
    assert features(front, gt, True, shape="scale_free").shape[1] == n_full - 3
    assert features(front, gt, True, shape="none").shape[1] == n_full - 5
    with pytest.raises(ConfigError, match="objectness.shape"):
        OBJECTNESS.build({**SMALL, "name": "learned", "shape": "sizes"})
