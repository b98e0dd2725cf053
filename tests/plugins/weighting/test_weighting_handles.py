"""Handle cue: a protruding knob or a dark bar is found at the right place in its rectangle."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.ops.handles import (
    HANDLE_FEATURES,
    depth_handle_cues,
    depth_handle_mass,
    handle_features,
    rgb_handle_cues,
)

OFF = HANDLE_FEATURES.index("off_centre")
MASS = HANDLE_FEATURES.index("log_mass")
BALANCE = HANDLE_FEATURES.index("balance")
HEIGHT = HANDLE_FEATURES.index("height")

# a door (tall, knob near its right edge) and a drawer (wide, knob centred in its upper half)
DOOR = np.array([20.0, 20.0, 180.0, 330.0])
DRAWER = np.array([200.0, 20.0, 480.0, 120.0])


def _kinect_front(rng, z=1.5, sigma=None, holes=0.05, h=350, w=500) -> np.ndarray:
    """A flat front at ``z`` m with Kinect-like axial noise and dropouts, and two knobs
    protruding 3 cm: the door's near its opening edge at mid-height, the drawer's centred."""
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2 if sigma is None else sigma
    depth = np.full((h, w), z, dtype=np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    for cx, cy in ((165, 175), (340, 55)):
        depth[(xx - cx) ** 2 + (yy - cy) ** 2 <= 8**2] -= 0.03
    depth += rng.normal(0, sigma, depth.shape).astype(np.float32)
    depth[rng.random(depth.shape) < holes] = 0.0
    return depth


@pytest.mark.parametrize("z", [1.0, 1.5, 2.0])
def test_depth_knob_found_at_its_place(z):
    depth = _kinect_front(np.random.default_rng(0), z=z)
    f = depth_handle_cues(depth, np.stack([DOOR, DRAWER]))
    assert f[0, MASS] > 0 and f[1, MASS] > 0  # both knobs seen through the noise
    assert f[0, OFF] > 0.1  # door: near a vertical side (offset from centre > 0.35)
    assert f[1, OFF] < -0.15  # drawer: centred
    assert f[1, HEIGHT] < 0  # drawer: upper half
    assert abs(f[0, HEIGHT]) < 0.15  # door: mid-height


@pytest.mark.parametrize("z", [1.0, 1.5])
def test_cut_in_grip_found_at_its_place(z):
    """A finger grip milled 1 cm deep, 2 cm wide, 20 cm long near the door's opening edge
    (a handle-less range's only handle) counts as handle mass, at the edge; the protrusion
    cue alone does not see it. (Beyond ~2 m the 2 cm groove is ~5 px wide and the Kinect
    noise is ~6 mm: it drowns.)"""
    rng = np.random.default_rng(3)
    px_per_cm = 500 / (100 * z)  # a ~1 m wide front seen from z metres, rectified to 500 px
    depth = np.full((350, 500), z, dtype=np.float32)
    x0, half = 168, int(round(px_per_cm))
    y0, y1 = 175 - int(10 * px_per_cm), 175 + int(10 * px_per_cm)
    depth[y0:y1, x0 - half : x0 + half] += 0.01
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    depth += rng.normal(0, sigma, depth.shape).astype(np.float32)
    depth[rng.random(depth.shape) < 0.05] = 0.0
    f = depth_handle_cues(depth, DOOR[None])
    assert f[0, MASS] > 0 and f[0, OFF] > 0.1  # seen, near the vertical side
    np.testing.assert_array_equal(depth_handle_cues(depth, DOOR[None], recess=False), 0.0)


def test_recessed_panel_and_gaps_are_not_grips():
    """A shaker door's recessed inner panel (wider than a handle) and the long gap between
    two fronts are recesses too, but no handle."""
    rng = np.random.default_rng(4)
    depth = np.full((350, 500), 1.5, dtype=np.float32)
    depth[60:290, 60:140] += 0.008  # the panel inside the door's frame
    depth[:, 188:192] += 0.02  # gap between the door and its neighbour, the whole height
    depth += rng.normal(0, 0.003, depth.shape).astype(np.float32)
    f = depth_handle_cues(depth, DOOR[None])
    assert f[0, MASS] < 0.05


def test_flat_noisy_front_has_no_handles():
    rng = np.random.default_rng(1)
    depth = np.full((350, 500), 2.0, dtype=np.float32) + rng.normal(0, 0.006, (350, 500))
    depth[rng.random(depth.shape) < 0.1] = 0.0
    mass = depth_handle_mass(depth.astype(np.float32))
    assert mass.mean() < 1e-4  # noise and dropouts do not fake knobs
    f = depth_handle_cues(depth.astype(np.float32), np.stack([DOOR, DRAWER]))
    np.testing.assert_array_equal(f, 0.0)  # "no evidence" is exactly neutral


def test_missing_depth_gives_finite_neutral_cues():
    boxes = np.stack([DOOR, DRAWER, [0.0, 0.0, 500.0, 350.0]])
    for depth in (np.zeros((350, 500), np.float32), _kinect_front(np.random.default_rng(2))):
        depth = depth.copy()
        depth[:, :250] = 0.0  # half the front without readings
        f = depth_handle_cues(depth, boxes)
        assert f.shape == (3, len(HANDLE_FEATURES)) and np.isfinite(f).all()
    assert depth_handle_cues(np.zeros((350, 500), np.float32), np.zeros((0, 4))).shape == (0, 10)


def test_rgb_bar_handle_position():
    gray = np.full((350, 500), 170, dtype=np.uint8)
    gray[140:210, 160:166] = 40  # vertical bar near the door's right edge
    gray[50:56, 310:370] = 40  # horizontal bar centred on the drawer
    f = rgb_handle_cues(gray, np.stack([DOOR, DRAWER]))
    assert f[0, MASS] > 0 and f[1, MASS] > 0
    assert f[0, OFF] > 0.1 and f[1, OFF] < -0.15
    # the same under a global gain change and a brightness offset
    g2 = np.clip(gray.astype(float) * 0.6 + 30, 0, 255).astype(np.uint8)
    f2 = rgb_handle_cues(g2, np.stack([DOOR, DRAWER]))
    assert f2[0, OFF] > 0.1 and f2[1, OFF] < -0.15


def test_long_gap_lines_are_not_handles():
    gray = np.full((350, 500), 170, dtype=np.uint8)
    gray[:, 248:252] = 60  # gap between two doors, the whole height
    gray[173:177, :] = 60  # and a rail across the front
    f = rgb_handle_cues(gray, np.array([[0.0, 0.0, 250.0, 175.0], [100.0, 50.0, 400.0, 300.0]]))
    np.testing.assert_array_equal(f[:, MASS], 0.0)


def test_symmetric_knob_pair_is_balanced():
    mass = np.zeros((100, 300), np.float32)
    mass[40:46, 40:46] = 1.0
    mass[40:46, 254:260] = 1.0
    f = handle_features(mass, np.array([[0.0, 0.0, 300.0, 100.0]]))
    assert f[0, BALANCE] > 0.4  # both sides carry the same mass: a drawer's pair
    mass[40:46, 254:260] = 0.0
    f = handle_features(mass, np.array([[0.0, 0.0, 300.0, 100.0]]))
    assert f[0, BALANCE] == pytest.approx(-0.5)  # one side only


def test_depth_model_with_handles_round_trips():
    import pickle

    from handmade import random_fronts

    from furniseg.core.registry import WEIGHTING
    from furniseg.core.types import Front
    from furniseg.plugins.weighting.shape_prior import training_set

    fronts = random_fronts(10, seed=5)
    _, x, _ = training_set(fronts, use_depth=True, handles=True)
    assert x.shape[1] == 4 + 6 + len(HANDLE_FEATURES) and np.isfinite(x).all()
    assert training_set(fronts, use_depth=True)[1].shape[1] == 10  # shape_only unchanged
    cfg = {"name": "codebook_svm", "patch_size": 16, "restarts": 1, "iterations": 20}
    model = WEIGHTING.build(cfg, use_depth=True).fit(fronts[:8])
    clone = WEIGHTING.build(cfg, use_depth=True)
    clone.set_state(pickle.loads(pickle.dumps(model.get_state())))
    f = fronts[9]
    f = Front(f.sample_id, f.rgb, f.depth, f.H, f.gt_boxes, f.gt_labels)
    np.testing.assert_allclose(clone.weigh(f, f.gt_boxes).probs, model.weigh(f, f.gt_boxes).probs)


def test_learn_exponents_finds_the_informative_factor():
    from furniseg.plugins.weighting.pooling import learn_exponents

    rng = np.random.default_rng(0)
    y = rng.integers(0, 3, 600)
    good = np.where(np.eye(3)[y] > 0, 0.8, 0.1) + rng.uniform(0, 0.3, (600, 3))
    noise = rng.dirichlet(np.ones(3), 600)
    logs = [np.log(good / good.sum(1, keepdims=True)), np.log(noise)]
    a = learn_exponents(logs, y, np.log(np.full(3, 1 / 3)))
    assert a[0] > 1.0 and a[1] < 0.3  # trust the informative factor, not the noise
    np.testing.assert_array_equal(learn_exponents(logs, np.zeros(600, int), np.zeros(3)), 1.0)


def test_model_saved_before_the_grip_cue_weighs_as_it_was_trained():
    """A state without ``shape_grips_`` (saved before the cut-in grips) scores with the
    protrusion cue only, exactly as a model trained with ``grips: false``."""
    from handmade import random_fronts

    from furniseg.core.registry import WEIGHTING

    fronts = random_fronts(8, seed=7)
    for f in fronts:  # a cut-in grip near each front's right edge
        f.depth[100:200, f.width - 60 : f.width - 52] += 0.012
    cfg = {"name": "shape_only"}
    old = WEIGHTING.build({**cfg, "grips": False}, use_depth=True).fit(fronts[:6])
    state = {k: v for k, v in old.get_state().items() if k != "shape_grips_"}
    clone = WEIGHTING.build(cfg, use_depth=True)  # grips: true by default
    clone.set_state(state)
    f = fronts[7]
    np.testing.assert_array_equal(clone.weigh(f, f.gt_boxes).probs, old.weigh(f, f.gt_boxes).probs)
    new = WEIGHTING.build(cfg, use_depth=True).fit(fronts[:6])
    assert new.shape_grips_ and not old.shape_grips_
