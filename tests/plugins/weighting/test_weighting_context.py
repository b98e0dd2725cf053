from __future__ import annotations

import cv2
import numpy as np
import pytest
from handmade import no_depth, random_fronts

from furniseg.core.registry import WEIGHTING
from furniseg.plugins.weighting.context import CONTEXT_FEATURES, context_features

SMALL = {"name": "codebook_svm", "patch_size": 16, "restarts": 1, "iterations": 20}
COL = {name: i for i, name in enumerate(CONTEXT_FEATURES)}


def _front_with_stack(rng, n_stack: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grey front: a column of equal drawers on the left, one lone panel of the same size
    on the right (nothing above or below it but the plain carcass)."""
    gray = np.full((360, 500), 170.0)
    h, w = 60.0, 160.0
    stack = np.array([[30, 30 + i * h, 30 + w, 30 + (i + 1) * h] for i in range(n_stack)])
    lone = np.array([[300, 150, 300 + w, 150 + h]])
    for x0, y0, x1, y1 in np.concatenate([stack, lone]).astype(int):
        cv2.rectangle(gray, (x0, y0), (x1 - 1, y1 - 1), 60.0, 2)
    gray += rng.normal(0, 3.0, gray.shape)
    return np.clip(gray, 0, 255).astype(np.uint8), stack, lone


def test_repeat_cues_see_the_stack():
    gray, stack, lone = _front_with_stack(np.random.default_rng(0))
    f = context_features(gray, np.concatenate([stack[1:2], lone]))
    inner, alone = f[0], f[1]
    assert inner[COL["repeat_v"]] > alone[COL["repeat_v"]] + 0.3
    assert inner[COL["continue_v"]] > alone[COL["continue_v"]] + 0.3
    # both have their own outline
    assert min(inner[COL["own_h"]], alone[COL["own_h"]]) > 0.3


def test_gain_and_offset_cancel_and_never_nan():
    gray, stack, lone = _front_with_stack(np.random.default_rng(1))
    boxes = np.concatenate([stack, lone, [[0, 0, 500, 360], [499, 359, 500, 360]]])
    f = context_features(gray, boxes)
    darker = np.clip(0.6 * gray.astype(np.float64) + 20, 0, 255).astype(np.uint8)
    np.testing.assert_allclose(context_features(darker, boxes), f, atol=0.08)
    assert f.shape == (len(boxes), len(CONTEXT_FEATURES)) and np.isfinite(f).all()
    flat = context_features(np.zeros((50, 60), np.uint8), boxes * 0.1)
    assert np.isfinite(flat).all()
    assert context_features(gray, np.zeros((0, 4))).shape == (0, len(CONTEXT_FEATURES))


@pytest.fixture(scope="module")
def fronts():
    return random_fronts(20, seed=5)


def test_context_reads_the_image_not_the_other_boxes(fronts):
    """The oracle scores the true rectangles alone, the pipeline inside ~1,000 proposals:
    a rectangle's weight must not depend on which other boxes are scored with it."""
    model = WEIGHTING.build(SMALL, use_depth=True).fit(fronts[:14])
    assert model.shape_context_
    f = fronts[16]
    rng = np.random.default_rng(3)
    x0, y0 = rng.uniform(0, 400, 300), rng.uniform(0, 250, 300)
    noise = np.stack([x0, y0, x0 + rng.uniform(8, 100, 300), y0 + rng.uniform(8, 100, 300)], 1)
    alone = model.weigh(f, f.gt_boxes).probs
    pooled = model.weigh(f, np.concatenate([noise, f.gt_boxes])).probs[len(noise) :]
    np.testing.assert_allclose(pooled, alone, atol=1e-9)


def test_context_switch_and_old_models(fronts):
    train = [no_depth(f) for f in fronts[:14]]
    on = WEIGHTING.build(SMALL, use_depth=False).fit(train)
    off = WEIGHTING.build({**SMALL, "context": False}, use_depth=False).fit(train)
    n_rgb = 4
    assert on.shape_.scaler_.n_features_in_ == n_rgb + len(CONTEXT_FEATURES)
    assert off.shape_.scaler_.n_features_in_ == n_rgb
    f = no_depth(fronts[17])
    assert not np.allclose(
        on.weigh(f, f.gt_boxes).factors["shape"], off.weigh(f, f.gt_boxes).factors["shape"]
    )
    # a model saved before the context cue (no ``shape_context_``) weighs as it was trained,
    # even when built from today's YAML (context: true)
    old = WEIGHTING.build(SMALL, use_depth=False)
    state = off.get_state()
    state.pop("shape_context_")
    old.set_state(state)
    np.testing.assert_allclose(old.weigh(f, f.gt_boxes).probs, off.weigh(f, f.gt_boxes).probs)


def test_shape_only_context_switch(fronts):
    train = [no_depth(f) for f in fronts[:14]]
    model = WEIGHTING.build({"name": "shape_only", "context": True}, use_depth=False).fit(train)
    f = no_depth(fronts[18])
    probs = model.weigh(f, f.gt_boxes).probs
    assert model.shape_.scaler_.n_features_in_ == 4 + len(CONTEXT_FEATURES)
    assert np.isfinite(probs).all()
    np.testing.assert_allclose(probs.sum(1), 1.0, atol=1e-9)
