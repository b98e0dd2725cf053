"""The dataset layout: writer/reader round trip and every validation error."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from furniseg.core.errors import InputError
from furniseg.data.cache import generate_to
from furniseg.data.coco import load_dataset, write_dataset
from furniseg.data.generator import generate
from furniseg.data.params import GeneratorParams

PARAMS = GeneratorParams(n=3, seed=5)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "set"
    generate_to(root, PARAMS, progress=False)
    return root


@pytest.fixture
def copy(dataset, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(dataset, dst)
    return dst


def _edit(root, fn):
    path = root / "annotations.json"
    doc = json.loads(path.read_text())
    fn(doc)
    path.write_text(json.dumps(doc))


def test_round_trip_equals_the_generated_samples(dataset):
    loaded = load_dataset(dataset)
    made = list(generate(PARAMS))
    assert [s.id for s in loaded] == [s.id for s in made]
    for a, b in zip(loaded, made, strict=True):
        assert a.stem == b.stem and a.file_name == b.file_name
        assert np.array_equal(a.rgb, b.rgb)
        assert np.allclose(a.depth, b.depth, atol=1e-6)
        assert np.allclose(a.boxes, b.boxes, atol=2e-3) and np.array_equal(a.labels, b.labels)
        assert np.allclose(a.front_quad, b.front_quad, atol=1e-3)
        assert a.meta["archetype"] == b.meta["archetype"]


def test_layout_fields(dataset):
    doc = json.loads((dataset / "annotations.json").read_text())
    assert doc["categories"] == [
        {"id": 1, "name": "door"},
        {"id": 2, "name": "drawer"},
        {"id": 3, "name": "shelf"},
    ]
    im = doc["images"][0]
    assert {"id", "file_name", "width", "height", "depth_file", "depth_scale", "front_quad"} <= set(
        im
    )
    a = doc["annotations"][0]
    assert {"id", "image_id", "category_id", "bbox", "area", "iscrowd"} <= set(a) and a[
        "iscrowd"
    ] == 0
    depth = cv2.imread(str(dataset / im["depth_file"]), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)


def test_missing_file(copy):
    (copy / "rgb" / "synth_0001.png").unlink()
    with pytest.raises(InputError, match=r"synth_0001\.png: missing image file"):
        load_dataset(copy)


def test_unreadable_file(copy):
    (copy / "rgb" / "synth_0001.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match=r"synth_0001\.png: cannot be read as an image"):
        load_dataset(copy)


def test_missing_depth_file(copy):
    (copy / "depth" / "synth_0002.png").unlink()
    with pytest.raises(InputError, match=r"synth_0002\.png: missing depth file"):
        load_dataset(copy)


def test_depth_size_differs_from_image(copy):
    cv2.imwrite(str(copy / "depth" / "synth_0000.png"), np.zeros((240, 320), np.uint16))
    with pytest.raises(
        InputError, match=r"synth_0000\.png: depth size 320x240 differs from image size 640x480"
    ):
        load_dataset(copy)


def test_unknown_category(copy):
    _edit(copy, lambda d: d["annotations"][0].update(category_id=9))
    with pytest.raises(
        InputError, match=r"annotations\.json: annotation id=1 has unknown category_id 9"
    ):
        load_dataset(copy)


def test_box_outside_the_image(copy):
    _edit(copy, lambda d: d["annotations"][1].update(bbox=[600.0, 10.0, 80.0, 50.0]))
    with pytest.raises(
        InputError,
        match=r"annotation id=2 bbox .* lies outside image rgb/synth_\d+\.png \(640x480\)",
    ):
        load_dataset(copy)


def test_empty_dataset(copy):
    _edit(copy, lambda d: d.update(images=[], annotations=[]))
    with pytest.raises(InputError, match=r"annotations\.json: empty dataset"):
        load_dataset(copy)


def test_duplicate_image_id(copy):
    _edit(copy, lambda d: d["images"][1].update(id=d["images"][0]["id"]))
    with pytest.raises(InputError, match=r"annotations\.json: image id 1 appears twice"):
        load_dataset(copy)


def test_missing_annotations_and_not_a_folder(tmp_path):
    with pytest.raises(InputError, match="annotations.json: missing"):
        load_dataset(tmp_path)
    with pytest.raises(InputError, match="not a folder"):
        load_dataset(tmp_path / "nope")


def test_invalid_json(copy):
    (copy / "annotations.json").write_text("{broken")
    with pytest.raises(InputError, match="not valid JSON"):
        load_dataset(copy)


def _one_image_set(root, rgb_name, img, depth=None, scale=1000):
    root.mkdir(parents=True, exist_ok=True)
    (root / "rgb").mkdir(exist_ok=True)
    cv2.imwrite(str(root / rgb_name), img)
    im = {"id": 7, "file_name": rgb_name, "width": 64, "height": 48}
    if depth is not None:
        (root / "depth").mkdir(exist_ok=True)
        cv2.imwrite(str(root / "depth" / "a.png"), depth)
        im.update(depth_file="depth/a.png", depth_scale=scale)
    ann = {
        "id": 1,
        "image_id": 7,
        "category_id": 5,
        "bbox": [1, 2, 30, 20],
        "area": 600,
        "iscrowd": 0,
    }
    cats = [{"id": 5, "name": "drawer"}]  # foreign numbering: categories are matched by name
    doc = {"images": [im], "annotations": [ann], "categories": cats}
    (root / "annotations.json").write_text(json.dumps(doc))


def test_accepts_jpeg_grey_and_rgba_and_honours_depth_scale(tmp_path):
    rng = np.random.default_rng(0)
    bgr = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    _one_image_set(tmp_path / "j", "rgb/a.jpg", bgr)
    s = load_dataset(tmp_path / "j")
    assert s[0].rgb.shape == (48, 64, 3) and s[0].depth is None and s[0].front_quad is None
    grey = bgr[:, :, 0]
    _one_image_set(tmp_path / "g", "rgb/a.png", grey)
    g = load_dataset(tmp_path / "g")[0]
    assert np.array_equal(g.rgb[:, :, 0], grey) and np.array_equal(g.rgb[:, :, 2], grey)
    bgra = np.dstack([bgr, np.full((48, 64), 128, np.uint8)])
    tenth_mm = np.full((48, 64), 15000, np.uint16)
    _one_image_set(tmp_path / "a", "rgb/a.png", bgra, depth=tenth_mm, scale=10000)
    a = load_dataset(tmp_path / "a")[0]
    assert np.array_equal(a.rgb, bgr[:, :, ::-1])
    assert np.allclose(a.depth, 1.5)
    assert a.labels.tolist() == [1] and a.boxes.tolist() == [[1.0, 2.0, 31.0, 22.0]]


def test_writer_round_trips_in_memory_samples(tmp_path, dataset):
    samples = load_dataset(dataset)
    write_dataset(tmp_path / "w", samples)
    again = load_dataset(tmp_path / "w")
    for a, b in zip(samples, again, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and np.allclose(a.depth, b.depth)
        assert np.allclose(a.boxes, b.boxes, atol=2e-3)
