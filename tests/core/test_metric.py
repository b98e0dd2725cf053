"""Elements in metres (furniseg/core/metric.py): the front plane from depth, corners on it,
and joints whose positive direction opens the element towards the camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furniseg.core.errors import InputError
from furniseg.core.metric import (
    HINGES,
    Intrinsics,
    Plane,
    element_corners,
    fit_plane,
    joint,
    unit_plane,
)
from furniseg.data.generator import generate_sample
from furniseg.data.params import GeneratorParams

K = Intrinsics(525.0, 525.0, 320.0, 240.0)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _plane_depth(plane: Plane, shape=(480, 640)) -> np.ndarray:
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    rays = K.rays(np.c_[u.ravel(), v.ravel()])
    return (plane.d / (rays @ plane.normal)).reshape(shape)


def test_the_plane_of_a_turned_front_is_found_past_shelves_handles_and_holes():
    n = _rotation(np.array([0.0, 1.0, 0.0]), math.radians(25)) @ np.array([0.0, 0.0, -1.0])
    truth = Plane(n, -2.0)
    depth = _plane_depth(truth)
    depth[100:220, 80:300] += 0.35  # an open shelf
    depth[300:310, 100:400] -= 0.03  # a bar handle standing proud
    rng = np.random.default_rng(0)
    depth += rng.normal(0, 0.002, depth.shape)
    depth[rng.random(depth.shape) < 0.1] = 0.0  # missing readings
    got = fit_plane(depth, K)
    assert math.degrees(math.acos(min(1.0, got.normal @ n))) < 0.5
    assert abs(got.distance - 2.0) < 0.005 and got.metric


def test_corners_of_a_generated_front_lie_within_a_centimetre_of_the_truth():
    exact = generate_sample(GeneratorParams(n=1, seed=3, depth_noise=False), 0)
    noisy = generate_sample(GeneratorParams(n=1, seed=3), 0)
    k = Intrinsics.of(noisy.meta, noisy.rgb.shape[1], noisy.rgb.shape[0])
    plane = fit_plane(noisy.depth, k, noisy.front_quad)
    fronts = [b for b, lab in zip(exact.boxes, exact.labels, strict=True) if lab != 2]
    assert fronts
    for box in fronts:
        x0, y0, x1, y1 = box.astype(int)
        face = np.median(exact.depth[y0 + 3 : y1 - 3, x0 + 3 : x1 - 3])  # head-on: one depth
        truth = K.rays(np.array([[box[0], box[1]], [box[2], box[1]], [box[2], box[3]],
                                 [box[0], box[3]]])) * face  # fmt: skip
        err = np.linalg.norm(element_corners(box, plane, k) - truth, axis=1)
        assert err.max() < 0.01, err


@pytest.mark.parametrize("hinge", HINGES)
@pytest.mark.parametrize("turn", [0.0, 30.0])
def test_a_door_opens_towards_the_camera_about_its_hinge_side(hinge, turn):
    n = _rotation(np.array([0.0, 1.0, 0.0]), math.radians(turn)) @ np.array([0.0, 0.0, -1.0])
    plane = Plane(n, -1.5)
    corners = element_corners(np.array([200.0, 100.0, 300.0, 400.0]), plane, K)
    j = joint(corners, "revolute", plane, hinge)
    side = {"left": (0, 3), "right": (1, 2), "top": (0, 1), "bottom": (3, 2)}[hinge]
    a, b = corners[list(side)]
    assert np.allclose(j.origin, (a + b) / 2)
    assert abs(abs(j.axis @ (b - a)) / np.linalg.norm(b - a) - 1.0) < 1e-9  # along the side
    free = corners.mean(axis=0) * 2 - j.origin  # the opposite side's midpoint
    opened = j.origin + _rotation(j.axis, math.radians(10)) @ (free - j.origin)
    assert (opened - free) @ n > 0.01  # the free edge came towards the camera
    assert np.linalg.norm(opened) < np.linalg.norm(free)


def test_a_drawer_slides_along_the_normal_and_a_shelf_stays():
    plane = Plane(np.array([0.0, 0.0, -1.0]), -2.0)
    corners = element_corners(np.array([100.0, 100.0, 200.0, 150.0]), plane, K)
    j = joint(corners, "prismatic", plane)
    assert j.kind == "prismatic" and np.allclose(j.axis, [0, 0, -1])
    assert np.allclose(j.origin, corners.mean(axis=0)) and j.origin[2] == pytest.approx(2.0)
    assert joint(corners, "none", plane).kind == "none"
    with pytest.raises(ValueError, match="hinge None"):
        joint(corners, "revolute", plane)


def test_without_depth_the_layout_is_kept_and_flagged_not_metric():
    plane = unit_plane()
    c = element_corners(np.array([320.0, 240.0, 845.0, 765.0]), plane, K)
    assert not plane.metric and np.allclose(c[:, 2], 1.0)
    assert np.allclose(c[2, :2], [1.0, 1.0])  # 525 px at f = 525: one unit


def test_intrinsics_come_from_the_image_or_a_documented_default():
    assert Intrinsics.of(
        {"intrinsics": {"fx": 500, "fy": 510, "cx": 300, "cy": 200}}, 640, 480
    ) == (Intrinsics(500.0, 510.0, 300.0, 200.0))
    assert Intrinsics.of({}, 1280, 960) == Intrinsics(1050.0, 1050.0, 640.0, 480.0)
    with pytest.raises(InputError, match="intrinsics: needs numbers"):
        Intrinsics.of({"intrinsics": {"fx": 500}}, 640, 480)
    with pytest.raises(InputError, match="depth readings inside the front"):
        fit_plane(np.zeros((48, 64)), K)


def test_a_quad_is_read_corner_for_corner_like_a_box():
    plane = Plane(np.array([0.0, 0.6, -0.8]), -2.0)
    box = np.array([100.0, 120.0, 260.0, 200.0])
    quad = np.array([[100.0, 120.0], [260.0, 120.0], [260.0, 200.0], [100.0, 200.0]])
    assert np.allclose(element_corners(quad, plane, K), element_corners(box, plane, K))
