from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml
from handmade import class_accuracy, no_depth, random_fronts, without_depth

from furniseg.core.registry import WEIGHTING, check_params
from furniseg.core.types import Front

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf" / "weighting"
SMALL = {"name": "codebook_svm", "patch_size": 16, "restarts": 1, "iterations": 20}


@pytest.fixture(scope="module")
def fronts():
    return random_fronts(24, seed=2)


@pytest.fixture(scope="module")
def rgb_model(fronts):
    return WEIGHTING.build(SMALL, use_depth=False).fit([no_depth(f) for f in fronts[:18]])


def test_yaml_keys_are_parameters():
    for path in CONF.glob("*.yaml"):
        cfg = yaml.safe_load(path.read_text())
        cls = WEIGHTING.get(cfg.pop("name"))
        check_params(cls, cfg, f"weighting/{path.name}")
        WEIGHTING.build(yaml.safe_load(path.read_text()), use_depth=True)


def test_probs_sum_to_one_and_factors(rgb_model, fronts):
    f = no_depth(fronts[20])
    rng = np.random.default_rng(0)
    x0, y0 = rng.uniform(0, 400, 50), rng.uniform(0, 250, 50)
    boxes = np.stack([x0, y0, x0 + rng.uniform(1, 100, 50), y0 + rng.uniform(1, 100, 50)], 1)
    pool = rgb_model.weigh(f, np.concatenate([boxes, f.gt_boxes]))
    assert pool.probs.shape == (50 + len(f.gt_boxes), 3)
    np.testing.assert_allclose(pool.probs.sum(1), 1.0, atol=1e-9)
    assert np.isfinite(pool.probs).all() and (pool.probs >= 0).all()
    assert pool.front_size == (f.height, f.width)
    for key in ("appearance", "shape", "prior"):
        assert pool.factors[key].shape == pool.probs.shape
        np.testing.assert_allclose(pool.factors[key].sum(1), 1.0, atol=1e-9)
    # depth off: appearance separates the stacked drawers from the stacked shelves
    assert class_accuracy(rgb_model, [no_depth(g) for g in fronts[18:]]).min() > 0.9


def test_no_boxes(rgb_model, fronts):
    pool = rgb_model.weigh(no_depth(fronts[0]), np.zeros((0, 4)))
    assert pool.probs.shape == (0, 3)
    assert all(v.shape == (0, 3) for v in pool.factors.values())


def test_appearance_scores_own_class_best(rgb_model, fronts):
    errs, labels = [], []
    for f in fronts[18:]:
        errs.append(rgb_model.appearance_.errors(rgb_model.appearance_.patches(f, f.gt_boxes)))
        labels.append(f.gt_labels)
    errs, labels = np.concatenate(errs), np.concatenate(labels)
    for lab in range(3):
        own = errs[labels == lab, lab]
        for other in range(3):
            if other != lab:  # lower error = higher likelihood for the patch's own class
                assert np.median(own) < np.median(errs[labels == other, lab])


@pytest.mark.parametrize("switch", ["appearance", "shape", "prior"])
def test_factor_switches(fronts, switch):
    cfg = {
        **SMALL,
        "appearance": False,
        "shape": False,
        "prior": False,
        switch: True,
        "temper": 1.0,
    }
    model = WEIGHTING.build(cfg, use_depth=False).fit([without_depth(f) for f in fronts[:12]])
    pool = model.weigh(without_depth(fronts[20]), fronts[20].gt_boxes)
    np.testing.assert_allclose(pool.probs, pool.factors[switch], atol=1e-9)
    for other in {"appearance", "shape", "prior"} - {switch}:
        np.testing.assert_allclose(pool.factors[other], 1 / 3)


def test_depth_on_with_missing_readings(fronts):
    model = WEIGHTING.build(SMALL, use_depth=True).fit(fronts[:18])
    assert class_accuracy(model, fronts[18:]).min() > 0.95
    f = fronts[20]
    holes = f.depth.copy()
    holes[:, : f.width // 2] = 0.0  # half the front without readings
    for depth in (holes, np.zeros_like(f.depth)):
        g = Front(f.sample_id, f.rgb, depth, f.H, f.gt_boxes, f.gt_labels)
        probs = model.weigh(g, f.gt_boxes).probs
        assert np.isfinite(probs).all()
        np.testing.assert_allclose(probs.sum(1), 1.0, atol=1e-9)


def test_state_round_trip(rgb_model, fronts):
    f = no_depth(fronts[19])
    clone = WEIGHTING.build(SMALL, use_depth=False)
    clone.set_state(pickle.loads(pickle.dumps(rgb_model.get_state())))
    np.testing.assert_allclose(
        clone.weigh(f, f.gt_boxes).probs, rgb_model.weigh(f, f.gt_boxes).probs
    )


def test_release_likelihood_without_calibration(fronts):
    cfg = {**SMALL, "calibrate": False, "cues": False, "channels": "magnitude", "tau": 0.01}
    model = WEIGHTING.build(cfg, use_depth=False).fit([without_depth(f) for f in fronts[:12]])
    f = without_depth(fronts[20])
    app = model.weigh(f, f.gt_boxes).factors["appearance"]
    err = model.appearance_.errors(model.appearance_.patches(f, f.gt_boxes))
    expected = np.exp(-(err - err.min(1, keepdims=True)) / 0.01)
    np.testing.assert_allclose(app, expected / expected.sum(1, keepdims=True), atol=1e-9)
