"""run_errors.py on a run folder written to disk: the dataset found from the run's config,
the misses and false positives by kind and label, recall by size, and clear refusals."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))
from run_errors import analyse, dataset_root, neighbours  # noqa: E402


def xywh(x0: float, y0: float, x1: float, y1: float) -> list[float]:
    return [x0, y0, x1 - x0, y1 - y0]


def write_run(tmp: Path) -> tuple[Path, Path]:
    """A two-image test set (the dataset layout, annotations only) and a run that merges image 1's
    two drawers, finds its door, and misses image 2's small drawer entirely."""
    root = tmp / "data"
    root.mkdir()
    truth = {
        1: [((0, 0, 100, 50), 2), ((0, 50, 100, 100), 2), ((100, 0, 200, 100), 1)],
        2: [((10, 10, 30, 25), 2), ((50, 0, 200, 150), 1)],
    }
    ann = {
        "images": [
            {"id": i, "file_name": f"rgb/{i}.png", "width": 200, "height": 160,
             "front_quad": [[0, 0], [200, 0], [200, 160], [0, 160]], "distance_m": 1.0 + i}
            for i in truth
        ],
        "annotations": [
            {"id": 10 * i + k, "image_id": i, "category_id": c, "bbox": xywh(*b),
             "area": 1.0, "iscrowd": 0}
            for i, els in truth.items() for k, (b, c) in enumerate(els)
        ],
        "categories": [{"id": 1, "name": "door"}, {"id": 2, "name": "drawer"},
                       {"id": 3, "name": "shelf"}],
    }  # fmt: skip
    (root / "annotations.json").write_text(json.dumps(ann))
    run = tmp / "runs" / "outputs" / "abc"
    run.mkdir(parents=True)
    preds = [
        {"fold": 0, "image_id": 1, "results": [
            {"bbox": xywh(0, 0, 100, 100), "label": "drawer"},
            {"bbox": xywh(100, 0, 200, 100), "label": "door"}]},
        {"fold": 1, "image_id": 2, "results": [
            {"bbox": xywh(50, 0, 200, 150), "label": "door"}]},
    ]  # fmt: skip
    (run / "predictions.jsonl").write_text("\n".join(json.dumps(p) for p in preds) + "\n")
    (run / "config.json").write_text(json.dumps({"data": {"name": "coco", "root": str(root)}}))
    (run / "metrics.json").write_text(json.dumps({"structure/recall": 0.6}))
    return run, root


def test_counts_by_kind_label_and_size(tmp_path: Path) -> None:
    run, root = write_run(tmp_path)
    assert dataset_root(run, "") == root
    res = analyse(run, root)
    assert res["n_images"] == 2 and res["n_pred"] == 3
    assert res["fn"] == {"merged": 2, "fragmented": 0, "shifted": 0, "uncovered": 1}
    assert res["fn_label"] == {("merged", "drawer"): 2, ("uncovered", "drawer"): 1}
    assert res["fp"]["merge"] == 1 and sum(res["fp"].values()) == 1
    hits = {(r["label"], r["side"]): r["hit"] for r in res["rows"]}
    assert hits == {("drawer", 50): False, ("door", 100): True, ("drawer", 15): False,
                    ("door", 150): True}  # fmt: skip
    one = analyse(run, root, fold=1)
    assert one["n_images"] == 1 and one["fn"]["uncovered"] == 1 and one["fn"]["merged"] == 0


def test_found_elements_sides_are_measured_against_the_truth(tmp_path: Path) -> None:
    run, root = write_run(tmp_path)
    preds = [json.loads(x) for x in (run / "predictions.jsonl").read_text().splitlines()]
    preds[0]["results"][1]["bbox"] = xywh(110, 0, 200, 95)  # the door: left +10 %, bottom -5 %
    (run / "predictions.jsonl").write_text("\n".join(json.dumps(p) for p in preds) + "\n")
    off = analyse(run, root)["offsets"]
    assert off.shape == (2, 4)  # the door of image 1 and the door of image 2
    np.testing.assert_allclose(off[0], [0.1, 0.0, 0.0, -0.05])
    np.testing.assert_allclose(off[1], 0.0)


def test_cli_prints_the_report_and_refuses_a_wrong_folder(tmp_path: Path) -> None:
    run, _ = write_run(tmp_path)
    script = str(BENCH / "run_errors.py")
    out = subprocess.run([sys.executable, script, str(run)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "recall 0.400 (the run's structure/recall 0.600)" in out.stdout
    assert "misses 3: merged 2" in out.stdout
    assert "recall by label: door: 1.000 (2) | drawer: 0.000 (3)" in out.stdout
    bad = subprocess.run([sys.executable, script, str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode != 0 and "no predictions.jsonl" in bad.stderr


def test_synthetic_runs_find_their_cache_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run, _ = write_run(tmp_path)
    (run / "config.json").write_text(json.dumps({"data": {"name": "synthetic", "n": 8, "seed": 3}}))
    monkeypatch.chdir(tmp_path)
    path = dataset_root(run, "")
    assert path.parent == tmp_path / "runs" / "datasets" and path.name.startswith("synthetic-")
    from furniseg.plugins.data.synthetic import SyntheticDataset

    assert path.name == f"synthetic-{SyntheticDataset(n=8, seed=3).params().cache_key()}"
    with pytest.raises(SystemExit, match="no annotations.json"):
        analyse(run, path)


def test_seams_measure_merged_and_separated_neighbours(tmp_path: Path) -> None:
    """Image 1: two stacked drawers with a dark seam between them, 5 mm deep in the depth
    map, merged by the run. Image 2: two doors side by side with no seam to see, both
    found. Image 3: two stacked drawers with no seam to see, merged."""
    root = tmp_path / "data"
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    img = np.full((160, 200, 3), 128, np.uint8)
    img[49:51, :100] = 68  # the seam at y = 50, 60 grey levels deep
    cv2.imwrite(str(root / "rgb" / "1.png"), img)
    depth = np.full((160, 200), 1500, np.uint16)  # millimetres
    depth[49:51, :100] = 1505
    cv2.imwrite(str(root / "depth" / "1.png"), depth)
    for i in (2, 3):
        cv2.imwrite(str(root / "rgb" / f"{i}.png"), np.full((160, 200, 3), 128, np.uint8))
    truth = {1: [(0, 0, 100, 50), (0, 50, 100, 100)], 2: [(0, 0, 100, 150), (100, 0, 200, 150)],
             3: [(0, 0, 100, 50), (0, 50, 100, 100)]}  # fmt: skip
    ann = {
        "images": [{"id": i, "file_name": f"rgb/{i}.png", "width": 200, "height": 160}
                   | ({"depth_file": "depth/1.png", "depth_scale": 1000} if i == 1 else {})
                   for i in truth],
        "annotations": [{"id": 10 * i + k, "image_id": i, "category_id": 2, "bbox": xywh(*b),
                         "area": 1.0, "iscrowd": 0}
                        for i, els in truth.items() for k, b in enumerate(els)],
        "categories": [{"id": 1, "name": "door"}, {"id": 2, "name": "drawer"}],
    }  # fmt: skip
    (root / "annotations.json").write_text(json.dumps(ann))
    run = tmp_path / "run"
    run.mkdir()
    preds = [
        {"image_id": 1, "results": [{"bbox": xywh(0, 0, 100, 100)}]},
        {"image_id": 2, "results": [{"bbox": xywh(*b)} for b in truth[2]]},
        {"image_id": 3, "results": [{"bbox": xywh(0, 0, 100, 100)}]},
    ]
    (run / "predictions.jsonl").write_text("\n".join(json.dumps(p) for p in preds) + "\n")
    gt = np.array(truth[1], float)
    assert neighbours(gt) == [(0, 1, True)]
    assert neighbours(np.array(truth[2], float)) == [(0, 1, False)]
    res = analyse(run, root, seams=True)["seams"]
    assert res["merged"] == [pytest.approx(60.0), 0.0]
    assert res["separated"] == [0.0]
    assert res["merged depth"] == [pytest.approx(5.0)]  # image 1's only: 3 has no depth
    # each merged element's shallowest merged seam: image 1's two at 60, image 3's at 0
    assert sorted(res["merged elements"]) == [0.0, 0.0, pytest.approx(60.0), pytest.approx(60.0)]
    script = str(BENCH / "run_errors.py")
    out = subprocess.run([sys.executable, script, str(run), "--root", str(root), "--seams"],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "merged neighbours: 2 pairs" in out.stdout
    assert "depth seam (mm farther) p10/25/50/75/90 5.0 / 5.0 / 5.0 / 5.0 / 5.0" in out.stdout
    assert "merged elements on a measured seam: 4, of them on one under 2 grey levels" in out.stdout
    assert "(not in the image): 2" in out.stdout
    assert "separated neighbours: 1 pairs" in out.stdout
