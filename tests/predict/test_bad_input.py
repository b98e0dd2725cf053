"""Bad input (docs/reference.md: exit codes): one clear line per bad file naming it and the problem,
the batch goes on, the end says how many failed, exit 2. Accepted oddities convert."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from furniseg_toy import tiny as T
from hypothesis import given, settings
from hypothesis import strategies as st

from furniseg.app.model import load_model
from furniseg.core.types import Sample


def write_png(path: Path, img: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    assert cv2.imwrite(str(path), img)
    return path


def good(seed: int = 0) -> np.ndarray:
    return T.furniture(seed).rgb


def error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("error: ")]


def records(out: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((out / "elements").glob("*.json"))}


def test_broken_image_files_each_fail_alone(tmp_path, tiny_model, predict):
    d = tmp_path / "imgs"
    write_png(d / "a_good.png", good(1))
    write_png(d / "z_good.png", good(2))
    ok, png = cv2.imencode(
        ".png", np.random.default_rng(0).integers(0, 255, (120, 160, 3), np.uint8)
    )
    flipped = bytearray(png.tobytes())
    flipped[len(flipped) // 2 : len(flipped) // 2 + 64] = bytes(64)  # damaged in the middle
    (d / "corrupt.png").write_bytes(bytes(flipped))
    (d / "truncated.png").write_bytes(png.tobytes()[: len(png) // 2])
    ok, jpg = cv2.imencode(".jpg", good(3))
    (d / "truncated.jpg").write_bytes(jpg.tobytes()[: len(jpg) * 2 // 3])
    write_png(d / "tiny1x1.png", np.zeros((1, 1, 3), np.uint8))
    (d / "empty.png").write_bytes(b"")
    (d / "notes.jpg").write_text("not a picture")
    code, out, err = predict(model=tiny_model, input=d, out=tmp_path / "out")
    lines = error_lines(err)
    assert code == 2
    assert len(lines) == 6, err
    expect = {
        "corrupt.png": "not a readable image",
        "truncated.png": "truncated",
        "truncated.jpg": "truncated",
        "tiny1x1.png": "is 1x1 px; furniseg needs at least 32 px",
        "empty.png": "the file is empty",
        "notes.jpg": "not a readable image",
    }
    for name, problem in expect.items():
        assert any(name in ln and problem in ln for ln in lines), (name, err)
    assert "6 of 8 images failed" in err
    assert "Traceback" not in err
    assert set(records(tmp_path / "out")) == {"a_good", "z_good"}
    assert (tmp_path / "out" / "overlays" / "a_good.png").is_file()
    results = json.loads((tmp_path / "out" / "predictions_coco.json").read_text())
    images = json.loads((tmp_path / "out" / "images.json").read_text())["images"]
    assert {r["image_id"] for r in results} <= {im["id"] for im in images}
    assert sorted(im["file_name"] for im in images) == ["a_good.png", "z_good.png"]


def test_grey_rgba_and_16bit_images_are_converted(tmp_path, tiny_model, predict):
    rgb = good(4)
    d = tmp_path / "imgs"
    write_png(d / "grey.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    write_png(d / "rgba.png", np.dstack([rgb[..., ::-1], np.full(rgb.shape[:2], 128, np.uint8)]))
    write_png(d / "deep.png", rgb[..., ::-1].astype(np.uint16) * 257)
    write_png(d / "plain.png", rgb)
    code, out, err = predict(model=tiny_model, input=d, out=tmp_path / "out")
    assert code == 0, err
    recs = records(tmp_path / "out")
    assert set(recs) == {"grey", "rgba", "deep", "plain"}
    # RGBA and 16-bit hold the same colours as the plain picture: the same segmentation
    assert recs["rgba"]["elements"] == recs["plain"]["elements"]
    assert recs["deep"]["elements"] == recs["plain"]["elements"]
    for r in recs.values():
        for e in r["elements"]:
            assert set(e["probs"]) == {"door", "drawer", "shelf"} and "confidence" in e
            assert len(e["quad"]) == 4 and len(e["front_bbox_xyxy"]) == 4
    assert "4 of 4 images segmented" in out


def test_very_large_image_is_segmented_downscaled_or_refused(tmp_path, tiny_model, predict):
    s = T.furniture(5)
    big = cv2.resize(s.rgb, (8000, 6000), interpolation=cv2.INTER_NEAREST)
    write_png(tmp_path / "big" / "big.png", big)
    code, out, err = predict(
        model=tiny_model, input=tmp_path / "big" / "big.png", out=tmp_path / "o1"
    )
    assert code == 0, err
    rec = records(tmp_path / "o1")["big"]
    assert (rec["width"], rec["height"]) == (8000, 6000)
    # segmented on a 2000x1500 copy, boxes mapped back to the original 8000x6000 pixels
    work = cv2.resize(big, (2000, 1500), interpolation=cv2.INTER_AREA)
    small = load_model(tiny_model).predict(Sample(id=1, stem="big", rgb=work)).elements
    assert rec["n_elements"] == len(small) > 0
    boxes = np.array([e["bbox_xyxy"] for e in rec["elements"]])
    np.testing.assert_allclose(boxes, small.boxes * 4, atol=0.01)
    assert boxes[:, 2].max() > 2000 and boxes[:, 2].max() <= 8000
    code, out, err = predict(
        model=tiny_model, input=tmp_path / "big" / "big.png", out=tmp_path / "o2", max_mp=40
    )
    assert code == 2
    assert re.search(
        r"big\.png: the image is 8000x6000 px \(48 MP\), above the 40 MP limit", err
    ), err


@pytest.fixture()
def depth_set(tmp_path):
    """rgb/ and depth/ side by side; each depth file has a different problem."""
    s = T.furniture(6)
    rgb, depth = tmp_path / "set" / "rgb", tmp_path / "set" / "depth"
    mm = np.round(s.depth * 1000).astype(np.uint16)
    problems = {
        "ok_png": (mm, None),
        "ok_npy": (s.depth.astype(np.float32), None),
        "ok_tiff": (s.depth.astype(np.float32), None),
        "exr": (b"v/1\x01 not really", "cannot read EXR"),
        "small": (mm[::2, ::2], "depth is 80x60 px, the image is 160x120 px"),
        "eight_bit": ((s.depth * 50).astype(np.uint8), "8-bit depth has no metric range"),
        "colour": (np.dstack([mm] * 3), "expected one channel"),
        "zeros": (np.zeros_like(mm), "every depth value is 0"),
        "nan": (np.where(s.depth > 2.1, np.nan, s.depth).astype(np.float32), "NaN/inf values"),
        "inf": (np.where(s.depth > 2.1, np.inf, s.depth).astype(np.float64), "NaN/inf values"),
        "negative": (s.depth - 2.5, "negative values"),
        "millimetres": (s.depth * 1000, "is not in metres"),
        "no_depth": (None, "no depth file with stem 'no_depth'"),
    }
    for stem, (arr, _) in problems.items():
        write_png(rgb / f"{stem}.png", s.rgb)
        if arr is None:
            continue
        depth.mkdir(parents=True, exist_ok=True)
        if isinstance(arr, bytes):
            (depth / f"{stem}.exr").write_bytes(arr)
        elif stem == "ok_tiff":
            assert cv2.imwrite(str(depth / f"{stem}.tiff"), arr)
        elif arr.dtype in (np.uint8, np.uint16):
            assert cv2.imwrite(str(depth / f"{stem}.png"), arr)
        else:
            np.save(depth / f"{stem}.npy", arr)
    return rgb, problems


def test_bad_depth_maps(tmp_path, tiny_depth_model, depth_set, predict):
    rgb, problems = depth_set
    code, out, err = predict(model=tiny_depth_model, input=rgb, out=tmp_path / "out")
    lines = error_lines(err)
    assert code == 2
    bad = {k: v[1] for k, v in problems.items() if v[1]}
    assert len(lines) == len(bad), err
    for stem, problem in bad.items():
        assert any(stem in ln and problem in ln for ln in lines), (stem, err)
    assert f"{len(bad)} of {len(problems)} images failed" in err
    recs = records(tmp_path / "out")
    assert set(recs) == {"ok_png", "ok_npy", "ok_tiff"}
    # 16-bit millimetres and float metres of the same depth give the same answer
    assert recs["ok_png"]["elements"] == recs["ok_npy"]["elements"] == recs["ok_tiff"]["elements"]


def test_nan_depth_as_no_reading_when_asked(tmp_path, tiny_depth_model, depth_set, predict):
    rgb, _ = depth_set
    code, out, err = predict(
        model=tiny_depth_model, input=rgb / "nan.png", out=tmp_path / "out", depth_nan="zero"
    )
    assert code == 0, err
    assert records(tmp_path / "out")["nan"]["depth_file"].endswith("nan.npy")


def test_depth_file_of_wrong_size_for_a_single_image(tmp_path, tiny_depth_model, predict):
    s = T.furniture(7)
    img = write_png(tmp_path / "one.png", s.rgb)
    np.save(tmp_path / "d.npy", s.depth[:, :-1])
    code, out, err = predict(
        model=tiny_depth_model, input=img, depth=tmp_path / "d.npy", out=tmp_path / "o"
    )
    assert code == 2 and "d.npy: depth is 159x120 px, the image is 160x120 px" in err


@pytest.mark.parametrize(
    ("front", "problem"),
    [
        ("10,10,300,10,300,100,10,100", "lie outside the 160x120 image"),
        ("10,10,150,110,150,10,10,110", "self-intersecting or not convex"),
        ("10,10,10,10,10,10,10,10", "self-intersecting or not convex"),
    ],
)
def test_bad_front_quads(tmp_path, tiny_model, predict, front, problem):
    img = write_png(tmp_path / "one.png", good(8))
    code, out, err = predict(model=tiny_model, input=img, out=tmp_path / "o", front=front)
    assert code == 2
    (line,) = error_lines(err)
    assert "one.png: front quad" in line and problem in line
    assert "1 of 1 images failed" in err


def test_front_argument_must_be_eight_numbers(tmp_path, tiny_model, predict):
    img = write_png(tmp_path / "one.png", good(8))
    code, out, err = predict(model=tiny_model, input=img, front="1,2,3")
    assert (
        code == 2
        and err.strip()
        == "error: front=1,2,3: expected 8 finite numbers x1,y1,...,x4,y4 (TL TR BR BL), got 3"
    )


def test_a_model_folder_that_is_not_a_model(tmp_path, predict):
    img = write_png(tmp_path / "one.png", good(9))
    (tmp_path / "notamodel").mkdir()
    code, out, err = predict(model=tmp_path / "notamodel", input=img)
    assert code == 2
    assert (
        err.strip()
        == f"error: model {tmp_path / 'notamodel'}: not a furniseg model (no model.json; save one with protocol=full)"
    )


def test_missing_input_and_unknown_key(tmp_path, tiny_model, predict):
    code, out, err = predict(model=tiny_model, input=tmp_path / "nope")
    assert code == 2 and "no such file or folder" in err
    code, out, err = predict(model=tiny_model, input=tmp_path, colour="red")
    assert code == 2 and "unknown key 'colour'" in err


def test_an_image_without_edges_gives_an_empty_segmentation(tmp_path, tiny_model, predict):
    img = write_png(tmp_path / "wall.png", np.full((120, 160, 3), 128, np.uint8))
    code, out, err = predict(model=tiny_model, input=img, out=tmp_path / "o")
    assert code == 0, err
    rec = records(tmp_path / "o")["wall"]
    assert rec["n_elements"] == 0 and rec["elements"] == [] and rec["results"] == []
    assert (tmp_path / "o" / "overlays" / "wall.png").is_file()


def test_real_plugins_on_an_image_without_edges(tmp_path, real_model, predict):
    img = write_png(tmp_path / "wall.png", np.full((240, 320, 3), 128, np.uint8))
    code, out, err = predict(model=real_model, input=img, out=tmp_path / "o")
    assert code == 0, err
    rec = records(tmp_path / "o")["wall"]
    # the real edge detector marks the front's outline, so at most the whole front remains
    assert rec["n_elements"] <= 1


@settings(max_examples=60, deadline=None)
@given(st.binary(min_size=0, max_size=400), st.sampled_from([".png", ".jpg", ".npy", ".tiff"]))
def test_random_bytes_are_input_errors_never_crashes(tmp_path_factory, data, ext):
    from furniseg.core.errors import InputError
    from furniseg.predict.reading import read_depth, read_image

    f = tmp_path_factory.mktemp("bytes") / f"x{ext}"
    prefix = {".png": b"\x89PNG\r\n\x1a\n", ".jpg": b"\xff\xd8\xff"}.get(ext, b"")
    f.write_bytes(prefix + data)
    for read in (lambda: read_image(f), lambda: read_depth(f, (40, 40))):
        with pytest.raises(InputError, match=re.escape(str(f))):
            read()


def test_an_internal_error_on_one_image_is_exit_1_and_the_batch_goes_on(tmp_path, predict):
    from furniseg.app.model import save_model
    from furniseg.core.pipeline import Pipeline

    cfg = T.tiny_cfg()
    cfg["edges"]["fail_flat"] = True
    model = save_model(Pipeline(cfg).fit([T.furniture(i) for i in range(6)]), tmp_path / "m")
    d = tmp_path / "imgs"
    write_png(d / "a_flat.png", np.full((120, 160, 3), 90, np.uint8))
    write_png(d / "b_good.png", good(11))
    code, out, err = predict(model=model, input=d, out=tmp_path / "o")
    assert code == 1
    (line,) = error_lines(err)
    assert line == f"error: {d / 'a_flat.png'}: internal error (RuntimeError: flat picture)"
    assert "1 of 2 images failed" in err and "Traceback" not in err
    assert set(records(tmp_path / "o")) == {"b_good"}
