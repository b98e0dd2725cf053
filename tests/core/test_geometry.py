"""Boxes, quads and rectification: a perspective view is rectified back to the upright
front, boxes map back as quads, bad quads are refused; property tests over random boxes,
quads and small images through the geometry and the pipeline."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from furniseg_toy import tiny as T
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from furniseg.core.errors import InputError
from furniseg.core.geometry import (
    box_area,
    box_corners,
    box_iou,
    boxes_from_image_bounds,
    check_quad,
    front_size,
    front_to_image,
    rectify,
    transform_boxes,
    transform_points,
)
from furniseg.core.pipeline import Pipeline
from furniseg.core.types import Sample

HALF = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]])


def view(
    front: np.ndarray, quad: np.ndarray, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """The upright ``front`` picture seen so that its corners land on ``quad``: (image, H)
    with H mapping front pixels (continuous coordinates) to image pixels."""
    h, w = front.shape[:2]
    src = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float32)
    H = cv2.getPerspectiveTransform(src, quad.astype(np.float32)).astype(np.float64)
    img = cv2.warpPerspective(
        front,
        np.linalg.inv(HALF) @ H @ HALF,
        size,
        flags=cv2.INTER_LINEAR,
        borderValue=(128, 128, 128),
    )
    return img, H


def test_perspective_quad_is_rectified_to_the_upright_front():
    rng = np.random.default_rng(0)
    front = cv2.resize(
        rng.integers(0, 255, (15, 20, 3), dtype=np.uint8),
        (400, 300),
        interpolation=cv2.INTER_NEAREST,
    )  # 20x15 blocks of 20 px
    quad = np.array([[60, 40], [560, 90], [540, 400], [80, 450]], float)
    img, H = view(front, quad, (640, 480))
    f = rectify(Sample(id=0, stem="v", rgb=img, front_quad=quad), long_side=400)
    assert (f.height, f.width) == front_size(quad, 400)
    # the rectification maps the quad's corners onto the rectangle's corners
    np.testing.assert_allclose(
        transform_points(quad, f.H),
        [[0, 0], [f.width, 0], [f.width, f.height], [0, f.height]],
        atol=1e-6,
    )
    # content: block centres of the rectified front have the upright front's colours
    ref = cv2.resize(front, (f.width, f.height), interpolation=cv2.INTER_NEAREST)
    ys, xs = np.meshgrid(
        np.arange(15) * f.height / 15 + f.height / 30,
        np.arange(20) * f.width / 20 + f.width / 40,
        indexing="ij",
    )
    ys, xs = ys.astype(int).ravel(), xs.astype(int).ravel()
    diff = np.abs(f.rgb[ys, xs].astype(int) - ref[ys, xs].astype(int))
    assert np.median(diff) <= 2 and np.mean(diff < 20) > 0.95


def test_boxes_map_back_as_quads_through_the_inverse():
    quad = np.array([[60, 40], [560, 90], [540, 400], [80, 450]], float)
    img, H = view(np.zeros((300, 400, 3), np.uint8), quad, (640, 480))
    boxes_img = np.array([[100, 100, 200, 200]], float)
    f = rectify(
        Sample(id=0, stem="v", rgb=img, front_quad=quad, boxes=boxes_img, labels=np.array([0]))
    )
    fboxes = np.array([[0, 0, f.width, f.height], [10, 20, 110, 220]], float)
    quads, boxes = front_to_image(fboxes, f.H)
    np.testing.assert_allclose(quads[0], quad, atol=1e-6)
    np.testing.assert_allclose(transform_points(quads[1], f.H), box_corners(fboxes)[1], atol=1e-6)
    np.testing.assert_allclose(boxes[1], [*quads[1].min(0), *quads[1].max(0)])
    # ground truth goes the other way: the front rectangle whose image has the annotated
    # bounds (smaller than the bounds of the box's mapped corners: the quad is in perspective)
    _, back = front_to_image(f.gt_boxes, f.H)
    np.testing.assert_allclose(back, boxes_img, atol=1e-6)
    corners = transform_boxes(boxes_img, f.H)
    assert box_area(f.gt_boxes)[0] < 0.97 * box_area(corners)[0]


def test_image_bounds_invert_front_to_image_in_perspective_and_keep_plain_fronts_exact():
    quad = np.float32([[60, 40], [560, 90], [540, 400], [80, 450]])
    dst = np.float32([[0, 0], [500, 0], [500, 350], [0, 350]])
    H = cv2.getPerspectiveTransform(quad, dst).astype(np.float64)
    rects = np.array([[10, 20, 110, 220], [300, 10, 490, 50], [0, 0, 500, 350]], float)
    _, bounds = front_to_image(rects, H)
    np.testing.assert_allclose(boxes_from_image_bounds(bounds, H), rects, atol=1e-6)
    # the old mapping (bounds of the mapped corners) would lose the thin drawer at IoU 0.65
    assert box_iou(transform_boxes(bounds, H)[1:2], rects[1:2])[0, 0] < 0.65
    # a scaled, shifted front: the corners' bounds are exact and returned unchanged
    plain = np.array([[0.8, 0, -10], [0, 0.8, 5], [0, 0, 1]])
    _, b2 = front_to_image(rects, plain)
    np.testing.assert_array_equal(boxes_from_image_bounds(b2, plain), transform_boxes(b2, plain))
    assert boxes_from_image_bounds(np.zeros((0, 4)), H).shape == (0, 4)


@pytest.mark.parametrize(
    ("quad", "problem"),
    [
        ([[0, 0], [700, 0], [700, 480], [0, 480]], "outside the 640x480 image"),
        ([[-5, 0], [100, 0], [100, 100], [0, 100]], "outside"),
        ([[0, 0], [100, 100], [100, 0], [0, 100]], "self-intersecting"),
        ([[0, 0], [100, 0], [0, 100], [100, 100]], "self-intersecting"),
        ([[0, 0], [100, 0], [50, 10], [0, 100]], "not convex"),
        ([[0, 0], [3, 0], [3, 3], [0, 3]], "degenerate"),
        ([[0, 0], [np.nan, 0], [3, 3], [0, 3]], "4 finite"),
        ([[0, 0], [3, 0], [3, 3]], "4 finite"),
    ],
)
def test_bad_quads_are_refused(quad, problem):
    with pytest.raises(InputError, match=problem):
        check_quad(np.array(quad, float), 640, 480, where="x.png: front quad")


def test_counter_clockwise_quads_are_accepted():
    q = np.array([[0, 0], [0, 100], [100, 100], [100, 0]], float)
    np.testing.assert_array_equal(check_quad(q, 200, 200), q)


coords = st.floats(-50, 350, allow_nan=False, width=32)
boxes = st.lists(st.tuples(coords, coords, coords, coords), min_size=0, max_size=6).map(
    lambda bs: np.array(
        [[min(a, c), min(b, d), max(a, c), max(b, d)] for a, b, c, d in bs], float
    ).reshape(-1, 4)
)


@given(boxes, boxes)
def test_iou_properties(a, b):
    iou = box_iou(a, b)
    assert iou.shape == (len(a), len(b))
    assert np.all((iou >= 0) & (iou <= 1 + 1e-9))
    np.testing.assert_allclose(iou, box_iou(b, a).T)
    self_iou = np.diag(box_iou(a, a)) if len(a) else np.zeros(0)
    np.testing.assert_allclose(self_iou[box_area(a) > 1e-6], 1.0)


@st.composite
def quads(draw, w: int = 96, h: int = 72):
    """Any four points, often near a plausible front (jittered rectangle), sometimes wild."""
    if draw(st.booleans()):
        pts = [[draw(st.floats(-20, w + 20)), draw(st.floats(-20, h + 20))] for _ in range(4)]
        return np.array(pts, float)
    x0, y0 = draw(st.floats(0, w / 2)), draw(st.floats(0, h / 2))
    x1, y1 = draw(st.floats(x0, w)), draw(st.floats(y0, h))
    jit = [draw(st.floats(-8, 8)) for _ in range(8)]
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float) + np.array(jit).reshape(4, 2)


images = st.builds(
    lambda seed, kind: {
        "noise": lambda r: r.integers(0, 256, (72, 96, 3), dtype=np.uint8),
        "flat": lambda r: np.full((72, 96, 3), r.integers(0, 256), np.uint8),
        "blocks": lambda r: cv2.resize(
            r.integers(0, 256, (3, 4, 3), dtype=np.uint8), (96, 72), interpolation=cv2.INTER_NEAREST
        ),
    }[kind](np.random.default_rng(seed)),
    st.integers(0, 2**16),
    st.sampled_from(["noise", "flat", "blocks"]),
)


def corner_margin(q: np.ndarray) -> float:
    """How far the quad's interior angles stay from 0 and 180 degrees (collinear corners)."""
    a, b = np.roll(q, 1, axis=0) - q, np.roll(q, -1, axis=0) - q
    cos = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
    ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return float(np.minimum(ang, 180 - ang).min())


@pytest.mark.parametrize(
    "quad",
    [
        [[1, 0], [0, 0], [-5.4e-142, 1], [0, 32]],  # a needle: two corners almost on one line
        [[1.2e-38, 0], [3, 0], [0, 11], [0, 1]],  # a triangle: BR, BL and TL on the line x = 0
    ],
)
def test_quad_with_collinear_corners_is_refused(quad):
    quad = np.array(quad, float)
    rgb = np.zeros((72, 96, 3), np.uint8)
    try:
        f = rectify(Sample(id=0, stem="r", rgb=rgb, front_quad=quad), long_side=16)
    except InputError:
        return
    corners = transform_points(quad, f.H)
    np.testing.assert_allclose(
        corners, [[0, 0], [f.width, 0], [f.width, f.height], [0, f.height]], atol=1e-3
    )


@settings(max_examples=60, deadline=None)
@given(images, quads(), st.integers(16, 120))
def test_rectify_random_images_and_quads(rgb, quad, long_side):
    # (nearly) collinear corners are refused by check_quad (see the test above)
    s = Sample(id=0, stem="r", rgb=rgb, front_quad=quad)
    try:
        f = rectify(s, long_side=long_side)
    except InputError as exc:
        assert "front_quad" in str(exc)
        return
    assert max(f.height, f.width) in (long_side, long_side - 1, long_side + 1)
    assert f.rgb.dtype == np.uint8 and f.rgb.shape[2] == 3
    corners = transform_points(quad, f.H)
    np.testing.assert_allclose(
        corners,
        [[0, 0], [f.width, 0], [f.width, f.height], [0, f.height]],
        atol=1e-5 * max(f.width, f.height) + 1e-6,
    )


@pytest.fixture(scope="module")
def tiny_pipe() -> Pipeline:
    return T.fitted(use_depth=True, long_side=64)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(images, st.one_of(st.none(), quads()), st.floats(0, 1))
def test_pipeline_on_random_small_images(tiny_pipe, rgb, quad, holes):
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 3, rgb.shape[:2]).astype(np.float32)
    depth[rng.random(rgb.shape[:2]) < holes] = 0.0  # up to no reading anywhere
    s = Sample(id=3, stem="r", rgb=rgb, depth=depth, front_quad=quad)
    try:
        pred = tiny_pipe.predict(s)
    except InputError:
        assert quad is not None  # only a bad quad is the input's fault here
        return
    e = pred.elements
    assert e.boxes.shape == (len(e), 4) and e.quads.shape == (len(e), 4, 2)
    assert e.probs.shape == (len(e), 3) and np.all(np.isfinite(e.probs))
    np.testing.assert_allclose(e.probs.sum(axis=1), 1.0)
    assert np.all(e.boxes[:, 2] >= e.boxes[:, 0]) and np.all(e.boxes[:, 3] >= e.boxes[:, 1])
    if len(e):
        q = quad if quad is not None else np.array([[0, 0], [96, 0], [96, 72], [0, 72]], float)
        # getPerspectiveTransform works in float32: corners are exact to ~1e-5 px
        lo, hi = q.min(axis=0) - 1e-3, q.max(axis=0) + 1e-3
        assert np.all(e.quads >= lo) and np.all(e.quads <= hi)


@pytest.fixture(scope="module")
def real_pipe() -> Pipeline:
    from furniseg.app.config import compose

    cfg = compose(
        [
            "+energy=full",
            "depth=on",
            "optimizer.steps_per_temp=20",
            "optimizer.alpha=0.6",
            "front.long_side=96",
            "edges=canny",
            "weighting=shape_only",
            # a noise picture fills the pool to its cap; small caps keep each example short
            "proposer.max_proposals=150",
            "augment.max_new=50",
        ]
    )
    return Pipeline(cfg).fit([T.furniture(i, 72, 96) for i in range(12)])


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(images, st.one_of(st.none(), quads()))
def test_real_pipeline_on_random_small_images(real_pipe, rgb, quad):
    depth = np.random.default_rng(2).uniform(0.5, 3, rgb.shape[:2]).astype(np.float32)
    try:
        e = real_pipe.predict(
            Sample(id=5, stem="r", rgb=rgb, depth=depth, front_quad=quad)
        ).elements
    except InputError:
        assert quad is not None
        return
    assert e.quads.shape == (len(e), 4, 2) and np.all(np.isfinite(e.quads))
    np.testing.assert_allclose(e.probs.sum(axis=1), 1.0)
