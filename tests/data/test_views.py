"""Views at an angle: the camera is turned and the scene rendered from it; annotations are
the projections of the 3D geometry; head-on images are those of the generator before."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from furniseg.core.errors import ConfigError
from furniseg.data.generator import generate_sample, layout_for
from furniseg.data.params import GeneratorParams
from furniseg.data.render import Camera, render
from furniseg.data.scene import build_scene

N = 6
ANGLED = GeneratorParams(n=N, seed=11, angled=1.0, depth_noise=False, noise=0.0, p_jpeg=0.0)


def _project(P: np.ndarray, k: dict) -> np.ndarray:
    P = np.asarray(P, dtype=np.float64)
    return np.stack(
        [k["fx"] * P[:, 0] / P[:, 2] + k["cx"], k["fy"] * P[:, 1] / P[:, 2] + k["cy"]], axis=1
    )


@pytest.fixture(scope="module")
def angled():
    return [generate_sample(ANGLED, i) for i in range(N)]


@pytest.fixture(scope="module")
def slab_doors():
    """Flat door faces (slab fronts), exact depth: the face's plane is all the depth shows."""
    p = GeneratorParams(
        n=8, seed=4, angled=1.0, depth_noise=False, noise=0.0, p_jpeg=0.0, only="slab"
    )
    return [generate_sample(p, i) for i in range(8)]


def test_the_views_are_angled_and_within_their_bounds(angled):
    for s in angled:
        v = s.meta["view"]
        assert abs(v["yaw_deg"]) <= 35.0 and abs(v["pitch_deg"]) <= 35.0
        assert 0.5 - 1e-9 <= v["height_m"] <= 1.8 + 1e-9
    assert max(abs(s.meta["view"]["yaw_deg"]) for s in angled) > 10.0
    assert max(abs(s.meta["view"]["pitch_deg"]) for s in angled) > 10.0
    p = GeneratorParams(n=4, angled=1.0, yaw_max=20.0, pitch_max=15.0, height_min=0.9,
                        height_max=1.5, noise=0.0, depth_noise=False)  # fmt: skip
    turned = 0
    for i in range(4):
        v = generate_sample(p, i).meta["view"]
        assert abs(v["yaw_deg"]) <= 20.0 and abs(v["pitch_deg"]) <= 15.0
        if (v["yaw_deg"], v["pitch_deg"]) != (0.0, 0.0):  # else: no view fits, head-on
            assert 0.9 - 1e-9 <= v["height_m"] <= 1.5 + 1e-9
            turned += 1
    assert turned >= 3


def test_front_quad_is_the_projection_of_the_front_corners(angled):
    skewed = 0
    for s in angled:
        k = s.meta["intrinsics"]
        uv = _project(np.asarray(s.meta["front_corners"]), k)
        assert np.abs(uv - s.front_quad).max() < 0.5, s.stem
        q = s.front_quad  # TL TR BR BL, inside the image
        assert q[0, 0] < q[1, 0] and q[3, 0] < q[2, 0] and q[0, 1] < q[3, 1] and q[1, 1] < q[2, 1]
        assert (q >= 0).all() and (q[:, 0] <= s.width).all() and (q[:, 1] <= s.height).all()
        # a front seen at an angle is no axis-aligned rectangle
        skewed += max(abs(q[0, 1] - q[1, 1]), abs(q[0, 0] - q[3, 0])) > 3.0
        # the front face holds every door and drawer face: in its plane, inside its corners
        f = np.asarray(s.meta["front_corners"])
        ex, ey = f[1] - f[0], f[3] - f[0]
        n = np.cross(ex, ey) / np.linalg.norm(np.cross(ex, ey))
        for lab, a in zip(s.labels, s.attrs, strict=True):
            if lab == 2:
                continue
            rel = np.asarray(a["corners"]) - f[0]
            assert np.abs(rel @ n).max() < 1e-3, s.stem
            for e in (ex, ey):
                share = rel @ e / (e @ e)
                assert (share > -1e-3).all() and (share < 1 + 1e-3).all(), s.stem
    assert skewed >= N // 2


def test_element_boxes_bound_their_projected_corners(angled):
    n = 0
    for s in angled:
        k = s.meta["intrinsics"]
        assert len(s.attrs) == len(s.boxes) >= 1
        for box, a in zip(s.boxes, s.attrs, strict=True):
            c = np.asarray(a["corners"])
            assert c.shape == (4, 3) and (c[:, 2] > 0).all()
            uv = _project(c, k)
            bounds = np.concatenate([uv.min(axis=0), uv.max(axis=0)])
            assert np.abs(bounds - box).max() < 0.5, (s.stem, box, bounds)
            assert box[0] >= 0 and box[1] >= 0 and box[2] <= s.width and box[3] <= s.height
            for hb in a["handles"]:  # a handle's box lies about its element's
                assert hb[0] >= box[0] - 30 and hb[2] <= box[2] + 30
                assert hb[1] >= box[1] - 30 and hb[3] <= box[3] + 30
            n += 1
    assert n >= 10


def _plane_depth(corners: np.ndarray, i: np.ndarray, j: np.ndarray, k: dict) -> np.ndarray:
    """Depth (camera z) where the rays through pixel centres (i, j) meet the corners' plane."""
    n = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    rays = np.stack(
        [(j + 0.5 - k["cx"]) / k["fx"], (i + 0.5 - k["cy"]) / k["fy"], np.ones(len(i))], axis=1
    )
    return (n @ corners[0]) / (rays @ n)


def test_depth_is_rendered_from_the_turned_camera(slab_doors):
    doors = 0
    for s in slab_doors:
        k = s.meta["intrinsics"]
        for lab, a in zip(s.labels, s.attrs, strict=True):
            if lab != 0:
                continue
            c = np.asarray(a["corners"])
            centre = c.mean(axis=0)
            (u, v) = _project(centre[None], k)[0]
            i, j = np.array([int(v)]), np.array([int(u)])
            # at the face's centre: the z of that 3D point (half a pixel off, a few mm)
            assert abs(float(s.depth[i[0], j[0]]) - centre[2]) < 0.006, s.stem
            # across the middle of the face: the plane's depth along each pixel's ray
            w = np.linspace(0.2, 0.8, 9)
            P = np.array([c[0] + x * (c[1] - c[0]) + y * (c[3] - c[0]) for x in w for y in w])
            uv = _project(P, k)
            for hb in a["handles"]:  # a handle and its shadow hide part of the face
                near = (uv[:, 0] > hb[0] - 3) & (uv[:, 0] < hb[2] + 3)
                uv = uv[~(near & (uv[:, 1] > hb[1] - 3) & (uv[:, 1] < hb[3] + 3))]
            ii, jj = uv[:, 1].astype(int), uv[:, 0].astype(int)
            err = np.abs(s.depth[ii, jj] - _plane_depth(c, ii, jj, k))
            assert np.mean(err < 0.0015) >= 0.9, (s.stem, np.median(err))
            doors += 1
    assert doors >= 5


def test_head_on_images_are_those_of_angled_zero():
    """With a share of angled views, the head-on images are exactly angled=0's."""
    base = GeneratorParams(n=6, seed=2)
    mixed = GeneratorParams(n=6, seed=2, angled=0.5)
    head_on = 0
    for i in range(6):
        b = generate_sample(mixed, i)
        if b.meta["view"]["yaw_deg"] != 0.0 or b.meta["view"]["pitch_deg"] != 0.0:
            continue
        a = generate_sample(base, i)
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
        assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.front_quad, b.front_quad)
        assert a.meta == b.meta
        head_on += 1
    assert 1 <= head_on <= 5  # some of each


def test_the_turned_ray_caster_unturned_is_the_head_on_one():
    """Each pixel's own ray (the angled path) with no turn meets what the separable
    head-on caster meets."""
    p = GeneratorParams(n=2, seed=9, width=320, height=240, focal=262.5)
    for i in range(2):
        layout, rng = layout_for(p, i)
        cam = Camera(p.focal, p.width, p.height)
        sc = build_scene(layout, cam, rng, p.distance_min, p.distance_max, p.p_objects, p.mix)
        args = (sc.light, sc.recesses, sc.occluder)
        a = render(sc.quads, sc.mats, cam, *args)
        b = render(sc.quads, sc.mats, Camera(p.focal, p.width, p.height, np.eye(3)), *args)
        assert np.abs(a["depth"] - b["depth"]).max() < 1e-5
        assert np.abs(a["rgb"] - b["rgb"]).max() < 1e-3
        assert np.abs(a["cos"] - b["cos"]).max() < 1e-5


# GENERATOR_VERSION 1.6 (before angled views) made these for GeneratorParams(seed=0,
# depth_noise=False, noise=0.0, p_jpeg=0.0): sha1 of the depth map's float32 bytes, boxes
REFERENCE = {
    0: "e7789c1b1d2ab69683a622d30119cdd04418f729",
    1: "7a46bdef46b8a7c40472c5e5caefeaf6d213d587",
}
REFERENCE_BOXES = {
    0: [
        [60.316586, 230.971307, 129.335687, 326.889785],
        [60.316586, 346.378153, 129.335687, 442.29663],
        [149.7604, 231.907652, 224.877924, 272.239092],
        [149.7604, 293.60015, 224.877924, 441.360285],
        [246.238983, 231.907652, 316.754169, 268.250017],
        [246.238983, 289.611075, 316.754169, 325.95344],
        [246.238983, 347.314498, 316.754169, 383.656862],
        [246.238983, 405.017921, 316.754169, 441.360285],
        [338.115227, 231.907652, 404.847332, 271.07034],
        [338.115227, 292.431398, 404.847332, 348.008237],
        [338.115227, 369.369295, 404.847332, 441.360285],
    ],
    1: [
        [67.780635, 20.237856, 215.391956, 211.887284],
        [67.669361, 219.267973, 216.881538, 412.348152],
    ],
}


@pytest.mark.parametrize("index", [0, 1])
def test_head_on_is_the_generator_before_angled_views(index):
    s = generate_sample(GeneratorParams(seed=0, depth_noise=False, noise=0.0, p_jpeg=0.0), index)
    assert hashlib.sha1(s.depth.tobytes()).hexdigest() == REFERENCE[index]
    assert np.allclose(s.boxes, np.asarray(REFERENCE_BOXES[index]), atol=1e-5)
    assert s.meta["view"]["yaw_deg"] == 0.0 and s.meta["view"]["pitch_deg"] == 0.0


def test_angled_generation_is_reproducible(angled):
    a = generate_sample(ANGLED, 2)
    b = angled[2]
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.front_quad, b.front_quad)
    assert a.meta == b.meta
    other = generate_sample(GeneratorParams(n=N, seed=12, angled=1.0), 2)
    assert other.meta["view"] != b.meta["view"]


def test_supersampled_angled_depth_is_the_centre_rays():
    small = dict(width=160, height=120, focal=131.25, angled=1.0, depth_noise=False)
    one = generate_sample(GeneratorParams(n=1, seed=5, **small), 0)
    three = generate_sample(GeneratorParams(n=1, seed=5, supersample=3, **small), 0)
    assert one.meta["view"] == three.meta["view"] and one.meta["view"]["yaw_deg"] != 0.0
    assert np.array_equal(one.depth, three.depth)


@pytest.mark.parametrize(
    "bad",
    [
        {"angled": 1.5},
        {"angled": -0.1},
        {"yaw_max": -1.0},
        {"pitch_max": 60.0},
        {"height_min": 2.0, "height_max": 1.0},
        {"height_min": 0.1},
    ],
)
def test_view_parameters_are_checked(bad):
    key = next(iter(bad))
    with pytest.raises(ConfigError, match=key):
        GeneratorParams(**bad)


def test_view_parameters_enter_the_cache_key():
    assert GeneratorParams().cache_key() != GeneratorParams(angled=0.3).cache_key()
    assert (
        GeneratorParams(angled=0.3).cache_key()
        != GeneratorParams(angled=0.3, yaw_max=20.0).cache_key()
    )
