"""furniseg.predict on folders and datasets: outputs, evaluation, reruns, rectification."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from furniseg_toy import tiny as T

from furniseg.app.experiment import score_prediction
from furniseg.app.model import load_model
from furniseg.core import evaluation as ev
from furniseg.core.geometry import box_corners, transform_points
from furniseg.data.coco import load_dataset


def _recs(out: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((out / "elements").glob("*.json"))}


def _no_time(m: dict[str, float]) -> dict[str, float]:
    return {k: v for k, v in m.items() if not k.startswith("time/")}


def test_dataset_is_evaluated_like_the_experiment(tmp_path, tiny_depth_model, predict):
    root = T.write_dataset(tmp_path / "set", [T.furniture(i) for i in range(20, 26)])
    code, out, err = predict(model=tiny_depth_model, input=root, out=tmp_path / "out")
    assert code == 0, err
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    pipe = load_model(tiny_depth_model)
    counts = ev.Counts()
    results = []
    for s in load_dataset(root):
        pred = pipe.predict(s)
        counts += score_prediction(s, pred, pipe)
        results.append((s.id, pred.elements))
    assert _no_time(written) == _no_time(ev.metrics(counts))
    assert "structure/f1" in out and "segmentation/combined" in out
    coco = json.loads((tmp_path / "out" / "predictions_coco.json").read_text())
    # COCO results use the dataset's own image ids and image-pixel [x, y, w, h] boxes
    for image_id, e in results:
        mine = [r for r in coco if r["image_id"] == image_id]
        assert len(mine) == len(e)
        for r, b, lab in zip(mine, e.boxes, e.labels, strict=True):
            np.testing.assert_allclose(r["bbox"], [b[0], b[1], b[2] - b[0], b[3] - b[1]], atol=0.01)
            assert r["category_id"] == lab + 1
    recs = _recs(tmp_path / "out")
    assert all(r["front_quad"] is not None for r in recs.values())  # the dataset's front_quad
    assert {r["image_id"] for r in recs.values()} == {120, 121, 122, 123, 124, 125}


def test_rerun_skips_finished_images_and_overwrite_redoes_them(tmp_path, tiny_model, predict):
    d = tmp_path / "imgs"
    d.mkdir()
    for i in range(4):
        cv2.imwrite(str(d / f"p{i}.png"), T.furniture(30 + i).rgb[..., ::-1])
    out = tmp_path / "out"
    code, first, err = predict(model=tiny_model, input=d, out=out)
    assert code == 0, err
    coco = (out / "predictions_coco.json").read_text()
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "elements").iterdir()}
    (out / "elements" / "p2.json").unlink()
    code, second, err = predict(model=tiny_model, input=d, out=out)
    assert code == 0 and "4 of 4 images segmented, 3 already done" in second
    assert second.count("elements (") == 1 and "p2.png" in second
    after = {p.name: p.stat().st_mtime_ns for p in (out / "elements").iterdir()}
    assert all(after[k] == v for k, v in mtimes.items() if k != "p2.json")
    assert (out / "predictions_coco.json").read_text() == coco
    code, third, err = predict(model=tiny_model, input=d, out=out, overwrite="true")
    assert code == 0 and "already done" not in third and third.count("elements (") == 4
    assert all(p.stat().st_mtime_ns > mtimes.get(p.name, 0) for p in (out / "elements").iterdir())


def test_another_model_does_not_reuse_old_results(tmp_path, tiny_model, tiny_depth_model, predict):
    img = tmp_path / "rgb" / "a.png"
    img.parent.mkdir()
    s = T.furniture(40)
    cv2.imwrite(str(img), s.rgb[..., ::-1])
    (tmp_path / "depth").mkdir()
    np.save(tmp_path / "depth" / "a.npy", s.depth)
    predict(model=tiny_model, input=img, out=tmp_path / "o")
    code, out, err = predict(model=tiny_depth_model, input=img, out=tmp_path / "o")
    assert code == 0 and "already done" not in out, err
    assert _recs(tmp_path / "o")["a"]["depth_file"].endswith("a.npy")


def test_n_jobs_writes_what_one_process_writes(tmp_path, tiny_model, tiny_depth_model, predict):
    """Worker processes (spawned, holding the model for the batch) give the same records,
    COCO results, metrics and error lines as the serial batch, in input order."""
    root = T.write_dataset(tmp_path / "set", [T.furniture(i) for i in range(40, 45)])
    loose = tmp_path / "loose"
    loose.mkdir()
    for i in range(3):
        cv2.imwrite(str(loose / f"p{i}.png"), T.furniture(50 + i).rgb[..., ::-1])
    (loose / "p1b.png").write_bytes(b"not a picture")
    runs = {}
    for n in ("1", "2"):
        out = tmp_path / f"out{n}"
        code, stdout, err = predict(model=tiny_depth_model, input=root, out=out, n_jobs=n)
        assert code == 0, err
        order = [line.split("]")[0] for line in stdout.splitlines() if line.startswith("[")]
        recs = {k: {**r, "timings": None} for k, r in _recs(out).items()}
        runs[n] = (recs, order, (out / "predictions_coco.json").read_text(),
                   _no_time(json.loads((out / "metrics.json").read_text())))  # fmt: skip
    assert runs["1"] == runs["2"]
    assert runs["2"][1] == [f"[{k}/5" for k in range(1, 6)]
    errs = {}
    for n in ("1", "2"):  # bad input in a worker: one line, the batch goes on, exit 2
        code, stdout, errs[n] = predict(model=tiny_model, input=loose, out=tmp_path / f"l{n}",
                                        n_jobs=n)  # fmt: skip
        assert code == 2 and "3 of 4 images segmented" in stdout
    assert errs["1"] == errs["2"] and errs["2"].count("p1b.png") == 1
    code, _, err = predict(model=tiny_depth_model, input=root, out=tmp_path / "c", n_jobs="0")
    assert code == 2 and "n_jobs=0" in err


def perspective_view(seed: int = 41) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An upright 200x150 front seen at an angle in a 320x240 picture: (image, quad, H)
    with H mapping front pixels to picture pixels."""
    front = T.furniture(seed, 150, 200, quad=False)
    src = np.array([[0, 0], [200, 0], [200, 150], [0, 150]], np.float32)
    quad = np.array([[40, 30], [290, 55], [280, 200], [50, 225]], np.float32)
    H = cv2.getPerspectiveTransform(src, quad).astype(np.float64)
    half = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]])
    M = np.linalg.inv(half) @ H @ half
    img = cv2.warpPerspective(front.rgb, M, (320, 240), borderValue=(170, 170, 170))
    return img, quad.astype(np.float64), H


def test_front_quad_rectifies_and_maps_back(tmp_path, tiny_model, predict):
    img, quad, _ = perspective_view()
    p = tmp_path / "angled.png"
    cv2.imwrite(str(p), img[..., ::-1])
    front = ",".join(f"{v:g}" for v in quad.reshape(-1))
    code, out, err = predict(model=tiny_model, input=p, out=tmp_path / "o", front=front)
    assert code == 0, err
    rec = _recs(tmp_path / "o")["angled"]
    assert rec["front_quad"] == quad.tolist() and rec["n_elements"] > 0
    h, w = rec["rectified_size"]
    assert max(h, w) == 160  # the tiny model's front.long_side
    # each element: its quad in the picture is its rectified box mapped through the inverse
    # of the rectification (quad corners -> rectangle corners)
    dst = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float32)
    Hrect = cv2.getPerspectiveTransform(quad.astype(np.float32), dst).astype(np.float64)
    for e in rec["elements"]:
        back = transform_points(
            box_corners(np.array(e["front_bbox_xyxy"]))[0], np.linalg.inv(Hrect)
        )
        np.testing.assert_allclose(back, np.array(e["quad"]), atol=0.02)
        x0, y0, x1, y1 = e["bbox_xyxy"]
        qx, qy = np.array(e["quad"])[:, 0], np.array(e["quad"])[:, 1]
        np.testing.assert_allclose(
            [x0, y0, x1, y1], [qx.min(), qy.min(), qx.max(), qy.max()], atol=0.02
        )
        # inside the front quad (with the rounding slack of the records)
        assert (
            cv2.pointPolygonTest(
                quad.astype(np.float32), (float(qx.mean()), float(qy.mean())), False
            )
            >= 0
        )
    assert (tmp_path / "o" / "overlays" / "angled.png").is_file()


def test_every_image_gets_its_3d_elements_and_a_urdf_that_loads(
    tmp_path, tiny_depth_model, predict
):
    yourdfpy = pytest.importorskip("yourdfpy")
    root = T.write_dataset(tmp_path / "set", [T.furniture(i) for i in range(30, 33)])
    code, out, err = predict(model=tiny_depth_model, input=root, out=tmp_path / "out")
    assert code == 0, err
    for stem, rec in _recs(tmp_path / "out").items():
        assert rec["front_plane"]["metric"] and rec["front_quads"] == [rec["front_quad"]]
        urdf = yourdfpy.URDF.load(
            str(tmp_path / "out" / "urdf" / f"{stem}.urdf"),
            load_meshes=False,
            build_collision_scene_graph=False,
        )
        moving = {j.name: j.type for j in urdf.robot.joints if j.type != "fixed"}
        drawers = [e for e in rec["elements"] if e["label"] == "drawer"]
        assert len([t for t in moving.values() if t == "prismatic"]) == len(drawers)
        for e in rec["elements"]:
            assert e["units"] == "m" and np.asarray(e["corners_3d"]).shape == (4, 3)
            assert (
                e["motion"]
                == {"door": "revolute", "drawer": "prismatic", "shelf": "none"}[e["label"]]
            )
            if e["label"] == "drawer":  # slides out along the normal, towards the camera
                assert e["joint"]["type"] == "prismatic" and e["joint"]["axis"][2] < -0.9


def test_front_auto_finds_the_front_of_a_photo_with_a_model_trained_on_given_fronts(
    tmp_path, tiny_model, predict
):
    from furniseg.core.geometry import quad_iou
    from furniseg.data.generator import generate_sample
    from furniseg.data.params import GeneratorParams

    s = generate_sample(GeneratorParams(n=4, seed=3, angled=1.0), 1)
    p = tmp_path / "photo.png"
    cv2.imwrite(str(p), s.rgb[..., ::-1])
    code, out, err = predict(model=tiny_model, input=p, out=tmp_path / "o", front="auto")
    assert code == 0, err
    assert "warning" not in err  # a front was found: no "whole image" note
    rec = _recs(tmp_path / "o")["photo"]
    (quad,) = rec["front_quads"]
    assert quad_iou(np.array(quad), s.front_quad) > 0.8
    assert rec["n_elements"] > 0 and (tmp_path / "o" / "overlays" / "photo.png").is_file()
