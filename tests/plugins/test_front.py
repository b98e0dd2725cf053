"""front=auto on depth maps of known scenes: the quad head-on and turned, two units on one
plane, a bare wall, no depth; a finder never sees a test image's annotations."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from furniseg_toy import tiny as T

from furniseg.core import registry as R
from furniseg.core.geometry import quad_iou
from furniseg.core.interfaces import FrontFinder
from furniseg.core.pipeline import Pipeline
from furniseg.core.types import Found, Sample
from furniseg.plugins.front.auto import AutoFront

W, H, F = 640, 480, 525.0


def _rot(yaw_deg: float) -> np.ndarray:
    a = np.radians(yaw_deg)  # camera turned about its vertical (y) axis
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def scene(
    units: list[tuple[float, float, float, float]], yaw: float = 0.0, z_front: float = 2.0
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Depth (z along the camera's axis) of a wall at 2.6 m, a floor 1 m below the camera and
    box fronts ``(x0, x1, y0, y1)`` (metres, world frame) on the plane z = ``z_front`` (each
    a 0.5 m deep box: its sides are there too), seen by a camera turned by ``yaw``; and each
    front's true image quad."""
    r = _rot(yaw)  # world -> camera
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    cam = np.stack([(u - W / 2) / F, (v - H / 2) / F, np.ones_like(u)], axis=-1)
    d = cam @ r  # world directions of the rays (r.T @ cam per pixel)
    best = np.full((H, W), np.inf)

    def hit(axis: int, at: float, lo: np.ndarray, hi: np.ndarray) -> None:
        nonlocal best
        with np.errstate(divide="ignore", invalid="ignore"):
            t = at / d[..., axis]
        p = d * t[..., None]
        ok = (t > 0) & np.isfinite(t)
        for k, (a, b) in enumerate(zip(lo, hi, strict=True)):
            if k != axis:
                ok &= (p[..., k] >= a) & (p[..., k] <= b)
        best = np.where(ok & (t < best), t, best)

    big = 50.0
    hit(2, 2.6, np.array([-big, -big, 0]), np.array([big, 1.0, 0]))  # wall
    hit(1, 1.0, np.array([-big, 0, 0]), np.array([big, 0, 2.6]))  # floor
    quads = []
    for x0, x1, y0, y1 in units:
        hit(2, z_front, np.array([x0, y0, 0]), np.array([x1, y1, 0]))
        for x in (x0, x1):  # the box's sides
            hit(0, x, np.array([0, y0, z_front]), np.array([0, y1, z_front + 0.5]))
        world = np.array(
            [[x0, y0, z_front], [x1, y0, z_front], [x1, y1, z_front], [x0, y1, z_front]]
        )
        c = world @ r.T
        quads.append(np.c_[F * c[:, 0] / c[:, 2] + W / 2, F * c[:, 1] / c[:, 2] + H / 2])
    # ray parameter t multiplies a camera ray with z = 1 after rotating back: z_cam = t
    depth = np.where(np.isfinite(best), best, 0.0).astype(np.float32)
    rng = np.random.default_rng(0)
    noisy = depth + rng.normal(0, 0.003, depth.shape).astype(np.float32) * (depth > 0)
    noisy[rng.random(depth.shape) < 0.05] = 0.0  # missing readings
    return noisy, quads


def _sample(depth: np.ndarray, quad: np.ndarray | None = None) -> Sample:
    return Sample(id=1, stem="s", rgb=np.zeros((H, W, 3), np.uint8), depth=depth, front_quad=quad)


def _corner_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max())


@pytest.mark.parametrize("yaw", [0.0, 25.0, -20.0])
def test_the_front_comes_back_within_a_few_pixels(yaw):
    cx = -2.0 * np.tan(np.radians(yaw))  # where the turned camera looks at z = 2 m
    depth, (truth,) = scene([(cx - 0.55, cx + 0.5, -0.4, 0.8)], yaw=yaw)
    assert (truth >= 0).all() and (truth[:, 0] <= W).all() and (truth[:, 1] <= H).all()
    found = AutoFront(use_depth=True, pretrained=False).find(_sample(depth))
    assert found.quads and not found.note
    assert _corner_err(found.quads[0], truth) < 6.0
    assert quad_iou(found.quads[0], truth) > 0.95


def test_two_units_with_a_gap_give_two_fronts():
    depth, truths = scene([(-1.0, -0.2, -0.3, 0.9), (0.2, 0.9, -0.3, 0.9)])
    found = AutoFront(use_depth=True, pretrained=False).find(_sample(depth))
    assert len(found.quads) == 2
    for t in truths:
        assert max(quad_iou(q, t) for q in found.quads) > 0.93


def test_the_line_quad_takes_the_place_of_the_depth_front_it_overlaps_and_the_rest_keep_order():
    depth, _ = scene([(-0.6, -0.4, -0.3, 0.9), (-0.25, 0.25, -0.3, 0.9), (0.4, 0.6, -0.3, 0.9)])
    finder = AutoFront(use_depth=True, pretrained=False, second_share=0.1)
    alone = finder.find(_sample(depth)).quads
    assert len(alone) == 3
    line_quad = alone[1] + 1.0  # what the line scorer chose: near the second depth front
    finder.scorer_ = {"stands for": np.zeros(1)}  # fitted: find asks the lines
    finder._lines.find = lambda *a, **k: line_quad  # type: ignore[method-assign]
    quads = finder.find(_sample(depth)).quads
    assert len(quads) == 3
    np.testing.assert_array_equal(quads[0], line_quad)
    np.testing.assert_array_equal(quads[1], alone[0])
    np.testing.assert_array_equal(quads[2], alone[2])


def test_a_bare_wall_gives_no_front_and_says_why():
    depth, _ = scene([])
    found = AutoFront(use_depth=True, pretrained=False).find(_sample(depth))
    assert found.quads == [] and "no vertical plane" in found.note


def test_without_depth_and_unfitted_the_whole_image_with_a_note():
    depth, _ = scene([(-0.6, 0.5, -0.4, 0.9)])
    found = AutoFront(use_depth=False, pretrained=False).find(_sample(depth))
    assert found.quads == [] and "not fitted" in found.note


def photo(seed: int, w: int = 320, h: int = 240) -> Sample:
    """A colour image (no depth) of a wall, a floor, a picture on the wall and a piece of
    furniture seen at a slant: its front a quad with doors drawn on it; ``front_quad`` set."""
    rng = np.random.default_rng(seed)
    rgb = np.zeros((h, w, 3), np.uint8)
    horizon = int(h * rng.uniform(0.6, 0.8))
    rgb[:horizon] = rng.integers(120, 230, 3)
    rgb[horizon:] = rng.integers(40, 140, 3)
    px, py = rng.uniform(0.05, 0.2) * w, rng.uniform(0.05, 0.2) * h  # a picture
    cv2.rectangle(rgb, (int(px), int(py)), (int(px + 40), int(py + 30)), (60, 50, 40), 3)
    x0, x1 = rng.uniform(0.3, 0.45) * w, rng.uniform(0.75, 0.92) * w
    y0, y1 = rng.uniform(0.15, 0.35) * h, horizon + rng.uniform(0.02, 0.1) * h
    slant = rng.uniform(-0.08, 0.08) * (y1 - y0)  # the far side shorter: a turned view
    quad = np.array([[x0, y0], [x1, y0 + slant], [x1, y1 - slant], [x0, y1]])
    body = tuple(int(v) for v in rng.integers(20, 110, 3))
    cv2.fillConvexPoly(rgb, np.round(quad).astype(np.int32), body)
    for t in np.linspace(0, 1, int(rng.integers(2, 4)) + 1)[1:-1]:  # door gaps
        top, bot = quad[0] + t * (quad[1] - quad[0]), quad[3] + t * (quad[2] - quad[3])
        cv2.line(rgb, tuple(map(int, top)), tuple(map(int, bot)), (10, 10, 10), 2)
    noise = rng.normal(0, 4, rgb.shape)
    rgb = np.clip(rgb + noise, 0, 255).astype(np.uint8)
    return Sample(id=seed, stem=f"p{seed}", rgb=rgb, depth=None, front_quad=quad)


def test_without_depth_the_fitted_colour_finder_finds_the_front():
    finder = AutoFront(use_depth=False).fit_samples([photo(i) for i in range(24)])
    assert finder.scorer_ is not None
    ious = []
    for i in range(100, 106):
        s = photo(i)
        found = finder.find(dataclasses.replace(s, front_quad=None))
        (quad,) = found.quads
        ious.append(quad_iou(quad, s.front_quad))
    assert np.median(ious) > 0.93 and min(ious) > 0.6, ious


@R.FRONT.register("test_spy")
class _Spy(FrontFinder):
    seen: list[Sample] = []

    def __init__(self, long_side: int = 500) -> None:
        self.long_side = long_side

    def find(self, sample: Sample) -> Found:
        _Spy.seen.append(sample)
        return Found([])


def test_a_finder_never_sees_the_annotations():
    s = T.furniture(3)
    assert s.front_quad is not None and len(s.boxes)
    cfg = T.tiny_cfg()
    cfg["front"] = {"name": "test_spy", "long_side": 160}
    pipe = Pipeline(cfg)
    pipe.find_fronts(s)
    (seen,) = _Spy.seen
    assert seen.front_quad is None and len(seen.boxes) == 0 and len(seen.labels) == 0
    assert seen.attrs == [] and seen.rgb is s.rgb


def test_auto_gives_the_same_quads_with_the_annotations_blanked():
    depth, (truth,) = scene([(-0.6, 0.5, -0.4, 0.9)], yaw=15.0)
    cfg = T.tiny_cfg(use_depth=True)
    cfg["front"] = {"name": "auto", "long_side": 160}
    pipe = Pipeline(cfg)
    with_truth = _sample(depth, truth)
    with_truth.boxes = np.array([[300.0, 200.0, 350.0, 260.0]])
    with_truth.labels = np.array([0])
    a = pipe.find_fronts(with_truth)
    b = pipe.find_fronts(dataclasses.replace(with_truth, front_quad=None, boxes=np.zeros((0, 4))))
    assert len(a.quads) == len(b.quads) == 1
    np.testing.assert_array_equal(a.quads[0], b.quads[0])


def test_the_colour_finders_scorer_is_saved_with_the_model(tmp_path):
    from furniseg.app.model import load_folder, save_model

    cfg = T.tiny_cfg()
    cfg["front"] = {"name": "auto", "long_side": 160}
    train = [photo(i) for i in range(12)]
    for s in train:  # the tiny stages learn from boxes: one door over the whole front
        x, y = s.front_quad[:, 0], s.front_quad[:, 1]
        s.boxes = np.array([[x.min(), y.min(), x.max(), y.max()]])
        s.labels = np.array([0])
    pipe = Pipeline(cfg).fit(train)
    loaded = load_folder(save_model(pipe, tmp_path / "m"))
    test = photo(200)
    a, b = pipe.find_fronts(test), loaded.find_fronts(test)
    assert len(a.quads) == 1 and a.note == ""
    np.testing.assert_array_equal(a.quads[0], b.quads[0])
    assert quad_iou(a.quads[0], test.front_quad) > 0.8


@pytest.mark.parametrize("use_depth", [False, True])
def test_the_shipped_scorer_finds_generated_fronts_for_an_unfitted_finder(use_depth):
    from furniseg.data.generator import generate_sample
    from furniseg.data.params import GeneratorParams
    from furniseg.plugins.front import shipped

    assert shipped.load(use_depth) is not None  # packaged with furniseg
    finder = AutoFront(use_depth=use_depth)  # not fitted: a model trained with front=given
    params = GeneratorParams(n=6, seed=3, angled=0.5)
    ious = []
    for i in range(6):
        s = generate_sample(params, i)
        found = finder.find(dataclasses.replace(s, front_quad=None, boxes=np.zeros((0, 4))))
        ious.append(max([quad_iou(q, s.front_quad) for q in found.quads] or [0.0]))
    assert np.median(ious) > 0.8, ious


def test_scorer_from_shipped_learns_nothing_and_finds_with_the_shipped_scorer():
    from furniseg.core.errors import ConfigError
    from furniseg.plugins.front import shipped

    train = [photo(i) for i in range(4)]
    test = photo(200)
    finder = AutoFront(use_depth=False, scorer_from="shipped", pretrained=False).fit_samples(train)
    assert finder.scorer_ is None  # nothing fitted: the shipped scorer is the scorer
    found = finder.find(test)
    want = finder._lines.find(test.rgb, shipped.load(False))
    assert len(found.quads) == 1 and found.note == ""
    np.testing.assert_array_equal(found.quads[0], want)
    assert callable(finder.fit)  # the plugin's fit method is not shadowed by the option
    with pytest.raises(ConfigError, match="front.scorer_from"):
        AutoFront(scorer_from="folds")
