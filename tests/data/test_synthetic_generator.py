"""The synthetic generator: determinism, ground-truth geometry, depth, label balance."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from furniseg.core.errors import ConfigError
from furniseg.core.types import LABELS
from furniseg.data.generator import _render, generate_sample, layout_for
from furniseg.data.materials import Material
from furniseg.data.params import GeneratorParams
from furniseg.data.render import Camera, Light, Quad
from furniseg.data.scene import Scene
from furniseg.data.sensor import axial_sigma, kinect_depth

N = 8


@pytest.fixture(scope="module")
def samples():
    p = GeneratorParams(n=N, seed=0)
    return [generate_sample(p, i) for i in range(N)]


def test_deterministic_for_a_seed():
    p = GeneratorParams(n=2, seed=7)
    a, b = generate_sample(p, 1), generate_sample(p, 1)
    assert np.array_equal(a.rgb, b.rgb)
    assert np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.labels, b.labels)
    c = generate_sample(GeneratorParams(n=2, seed=8), 1)
    assert not np.array_equal(a.rgb, c.rgb)


def test_sample_fields(samples):
    for s in samples:
        assert s.rgb.shape == (480, 640, 3) and s.rgb.dtype == np.uint8
        assert s.depth is not None and s.depth.shape == (480, 640) and s.depth.dtype == np.float32
        assert s.front_quad.shape == (4, 2)
        assert len(s.boxes) == len(s.labels) >= 1
        assert set(s.labels.tolist()) <= {0, 1, 2}
        assert np.all(s.boxes[:, 2] > s.boxes[:, 0]) and np.all(s.boxes[:, 3] > s.boxes[:, 1])


def test_every_box_inside_the_front_and_the_front_inside_the_image(samples):
    for s in samples:
        (x0, y0), (x1, y1) = s.front_quad[0], s.front_quad[2]
        assert 0 <= x0 < x1 <= s.width and 0 <= y0 < y1 <= s.height
        b = s.boxes
        assert np.all(b[:, 0] >= x0 - 1e-9) and np.all(b[:, 1] >= y0 - 1e-9)
        assert np.all(b[:, 2] <= x1 + 1e-9) and np.all(b[:, 3] <= y1 + 1e-9)


def test_true_elements_do_not_overlap(samples):
    for s in samples:
        b = s.boxes
        ox = np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0])
        oy = np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1])
        inter = np.clip(ox, 0, None) * np.clip(oy, 0, None)
        np.fill_diagonal(inter, 0.0)
        assert inter.max() < 1e-9, s.stem


def _inner(s, box, shrink=0.25):
    x0, y0, x1, y1 = box
    dx, dy = (x1 - x0) * shrink, (y1 - y0) * shrink
    d = s.depth[int(y0 + dy) : int(np.ceil(y1 - dy)), int(x0 + dx) : int(np.ceil(x1 - dx))]
    return d[d > 0]


def test_open_compartments_deeper_than_fronts():
    # classic compartments hold a few objects; real's filled shelves hold books up to the front
    p = GeneratorParams(n=40, seed=3, styles="classic")
    checked = 0
    for i in range(40):
        s = generate_sample(p, i)
        shelves = [b for b, lab in zip(s.boxes, s.labels, strict=True) if lab == 2]
        fronts = [b for b, lab in zip(s.boxes, s.labels, strict=True) if lab != 2]
        if not shelves or not fronts:
            continue
        front_depth = np.median(np.concatenate([_inner(s, b) for b in fronts]))
        for b in shelves:
            assert np.percentile(_inner(s, b), 75) > front_depth + 0.1, s.stem
        checked += 1
        if checked >= 4:
            break
    assert checked >= 2


@pytest.mark.parametrize("z", [1.0, 3.0])
def test_noise_spread_matches_sigma_z(z):
    rng = np.random.default_rng(0)
    plane = np.full((200, 200), z, np.float32)
    noisy = kinect_depth(plane, np.ones_like(plane), rng)
    err = noisy[noisy > 0] - z
    want = float(axial_sigma(np.float64(z), np.float64(0.0)))
    assert abs(err.std() / want - 1.0) < 0.2
    assert abs(err.mean()) < 0.2 * want


def test_depth_is_millimetre_quantised_and_has_missing_readings(samples):
    d = samples[0].depth
    mm = d[d > 0] * 1000.0
    assert np.allclose(mm, np.rint(mm), atol=1e-2)
    assert 0.0 < np.mean(d == 0) < 0.5


def test_grazing_angles_lose_readings():
    rng = np.random.default_rng(1)
    plane = np.full((100, 100), 1.5, np.float32)
    grazing = kinect_depth(plane, np.full_like(plane, np.cos(np.deg2rad(84))), rng)
    frontal = kinect_depth(plane, np.ones_like(plane), rng)
    assert np.mean(grazing == 0) > 0.6 and np.mean(frontal == 0) < 0.05


def test_layout_gives_the_labels_of_the_sample(samples):
    p = GeneratorParams(n=N, seed=0)
    for i in range(3):
        kinds = [c.kind for c in layout_for(p, i)[0].cells]
        assert [LABELS.index(k) for k in kinds] == samples[i].labels.tolist()


def test_label_balance_of_the_default_set():
    p = GeneratorParams()  # n=160, seed=0: the built-in set; labels come from the layouts
    counts = np.zeros(3)
    for i in range(p.n):
        kinds = [c.kind for c in layout_for(p, i)[0].cells]
        counts += np.bincount([LABELS.index(k) for k in kinds], minlength=3)
    assert np.all(counts / counts.sum() >= 0.20), counts


def test_lateral_noise_moves_depth_edges_by_sigma_l():
    rng = np.random.default_rng(2)
    step = np.full((3000, 100), 1.0, np.float32)
    step[:, 50:] = 2.0
    noisy = kinect_depth(step, np.ones_like(step), rng, edge_drop=0.0)
    near = noisy[:, 49]
    far_share = np.mean(near[near > 0] > 1.5)  # reads across the edge if the jitter is >= 0.5 px
    from scipy.stats import norm

    want = norm.sf(0.5 / 0.8)  # sigma_L = 0.8 px at a frontal surface
    assert abs(far_share - want) < 0.03
    assert np.mean(noisy[:, 45][noisy[:, 45] > 0] > 1.5) < 0.01


def _gap_scene(gap_px: float) -> Scene:
    """Two white panels 2 m away with a vertical gap ``gap_px`` pixels wide between them,
    in front of a black back board, centred between two pixel centres (x = 32)."""
    cam = Camera(500.0, 64, 48)
    z = 2.0
    x_gap = (32.0 - cam.cx) * z / cam.f  # the boundary between pixels 31 and 32
    half = 0.5 * gap_px * z / cam.f
    flat = np.zeros((256, 256))  # the textures are 256 x 256 tiles; flat = no texture
    white = Material("plain", np.ones(3), flat, flat)
    black = Material("plain", np.zeros(3), flat, flat)
    quads = [
        Quad(2, z, (-1.0, x_gap - half), (-1.0, 1.0), 0),
        Quad(2, z, (x_gap + half, 1.0), (-1.0, 1.0), 0),
        Quad(2, z + 0.05, (-1.0, 1.0), (-1.0, 1.0), 1),
    ]
    light = Light(np.array([0.0, 0.0, 1.0]), 1.0, 0.0, np.ones(3))
    return Scene(
        quads, [white, black], cam, light, [], None, np.zeros((0, 4)), np.zeros(0), None, z
    )


def test_supersampling_shows_a_gap_narrower_than_a_pixel():
    """One ray per pixel misses a 0.6 px gap between pixel centres; 3 x 3 rays see it as a
    column 0.6 x 3 / 3 = 60 % darker (2 of 3 ray columns of pixel 31 or 32 fall in it at most),
    and depth stays the centre ray's."""
    scene = _gap_scene(0.6)
    one = _render(scene, scene.cam, 1)
    nine = _render(scene, scene.cam, 3)
    assert one["rgb"].min() > 0.99  # the gap is gone
    dark = 1.0 - nine["rgb"][:, :, 0].mean(axis=0)
    assert np.argmax(dark) in (31, 32) and dark.max() >= 0.3
    assert np.allclose(np.delete(dark, [31, 32]), 0.0)
    assert np.array_equal(one["depth"], nine["depth"])


def test_supersampling_keeps_the_scene_and_depth():
    a = generate_sample(GeneratorParams(n=1, seed=3), 0)
    b = generate_sample(GeneratorParams(n=1, seed=3, supersample=3), 0)
    assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.labels, b.labels)
    assert np.array_equal(a.depth, b.depth)  # odd s: the centre ray's depth, same noise
    diff = np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max(axis=2)
    assert 0.0 < np.mean(diff > 20) < 0.1  # only at edges and fine texture


def test_the_cache_key_follows_every_parameter():
    assert GeneratorParams().cache_key() == GeneratorParams(n=160, styles="real").cache_key()
    assert GeneratorParams(supersample=3).cache_key() != GeneratorParams().cache_key()
    assert GeneratorParams(styles="classic").cache_key() != GeneratorParams().cache_key()
    real = GeneratorParams(styles="real")
    assert GeneratorParams(styles="real", leave_out="shaker").cache_key() != real.cache_key()
    with pytest.raises(ConfigError, match="supersample"):
        GeneratorParams(supersample=0)


def test_the_supersample_picture_puts_both_renderings_of_the_front_side_by_side(tmp_path):
    from furniseg.data.pictures import main

    assert main([f"out={tmp_path}", "aa=0", "seed=3", "width=160", "height=120", "focal=131"]) == 0
    img = cv2.imread(str(tmp_path / "dataset_supersample.png"))
    s = generate_sample(GeneratorParams(n=1, seed=3, width=160, height=120, focal=131.0), 0)
    (x0, y0), (x1, y1) = np.floor(s.front_quad.min(0)), np.ceil(s.front_quad.max(0))
    assert img.shape[:2] == (3 * (y1 - y0), 6 * (x1 - x0))
    left, right = np.split(img, 2, axis=1)
    assert not np.array_equal(left, right)
