"""The oracle check: a pipeline whose selection returns the ground truth scores 1.0,
through the real experiment runner, real image-frame mapping and a real MLflow store."""

import numpy as np
import pytest

from furniseg.core import registry as R
from furniseg.core.interfaces import (
    Dataset,
    EdgeDetector,
    LineDetector,
    Optimizer,
    Proposer,
    WeightingModel,
)
from furniseg.core.types import EdgeMap, Lines, ProposalPool, Sample, Selection, WeightedPool


def make_sample(i: int) -> Sample:
    rng = np.random.default_rng(i)
    h, w = 240, 320
    rgb = rng.integers(80, 120, (h, w, 3), dtype=np.uint8)
    quad = np.array([[40, 20], [280, 20], [280, 220], [40, 220]], float)
    boxes = np.array([[40, 20, 160, 220], [160, 20, 280, 120], [160, 120, 280, 220]], float)
    return Sample(
        id=100 + i, stem=f"s{i}", rgb=rgb, front_quad=quad, boxes=boxes, labels=np.array([0, 1, 2])
    )


@R.DATA.register("oracle_test_memory")
class MemoryData(Dataset):
    def __init__(self, n: int = 4) -> None:
        self.n = n

    def load(self):
        return [make_sample(i) for i in range(self.n)]


@R.EDGES.register("oracle_test_edges")
class NoEdges(EdgeDetector):
    def detect(self, front):
        return EdgeMap(np.zeros(front.gray.shape, np.float32), np.zeros(front.gray.shape, bool))


@R.LINES.register("oracle_test_lines")
class NoLines(LineDetector):
    def detect(self, front, edges):
        return Lines(np.array([0.0, front.height]), np.array([0.0, front.width]))


@R.PROPOSER.register("oracle_test_truth")
class TruthPlusJunk(Proposer):
    def propose(self, front, edges, lines):
        junk = np.array([[0, 0, front.width, front.height], [5, 5, 50, 50]], float)
        return ProposalPool(np.vstack([front.gt_boxes, junk]), n_initial=len(front.gt_boxes) + 2)


@R.WEIGHTING.register("oracle_test_labels")
class TruthLabels(WeightingModel):
    def weigh(self, front, boxes):
        probs = np.full((len(boxes), 3), 1 / 3)
        for i, b in enumerate(boxes):
            hit = np.flatnonzero(np.all(np.abs(front.gt_boxes - b) < 1e-9, axis=1))
            if len(hit):
                probs[i] = np.eye(3)[front.gt_labels[hit[0]]]
        return WeightedPool(boxes, probs, (front.height, front.width))


@R.OPTIMIZER.register("oracle_test_select")
class SelectCertain(Optimizer):
    def select(self, pool, terms, moves, seed):
        rect = np.flatnonzero(pool.probs.max(axis=1) > 0.99)
        entries = rect * 3 + pool.probs[rect].argmax(axis=1)
        return Selection(
            entries=entries,
            energy=0.0,
            info={"proposals_per_s": 1.0, "acceptance": 1.0, "trace": [1.0, 0.0]},
        )


@R.ENERGY.register("oracle_test_term")
class ZeroTerm:
    def __init__(self) -> None:
        pass


@R.MOVES.register("oracle_test_move")
class NoMove:
    def __init__(self) -> None:
        pass


def oracle_cfg():
    return {
        "data": {"name": "oracle_test_memory", "n": 4},
        "test_data": None,
        "protocol": {"name": "cv", "folds": 2},
        "depth": {"enabled": False},
        "edges": {"name": "oracle_test_edges"},
        "lines": {"name": "oracle_test_lines"},
        "proposer": {"name": "oracle_test_truth"},
        "augment": {"name": "oracle_test_none"},
        "weighting": {"name": "oracle_test_labels"},
        "objectness": {"name": "none"},
        "optimizer": {"name": "oracle_test_select"},
        "refine": {"name": "none"},
        "handles": {"name": "none"},
        "articulation": {"name": "none"},
        "energy": {"terms": {"oracle_test_term": {"weight": 1.0}}},
        "moves": {"kernels": {"oracle_test_move": {"weight": 1.0}}},
        "tracking": {"uri": None, "experiment": "oracle"},
        "seed": 0,
        "n_jobs": 1,
        "front": {"name": "given", "long_side": 200},
        "artifacts": {"overlays": 1, "traces": 1},
    }


@R.AUGMENT.register("oracle_test_none")
class KeepPool:
    def augment(self, front, edges, pool):
        return pool

    def fit(self, fronts):
        return self


def test_oracle_selection_scores_one(tmp_path, monkeypatch, capsys):
    from mlflow.tracking import MlflowClient

    from furniseg.app.experiment import run_experiment

    monkeypatch.chdir(tmp_path)
    m = run_experiment(oracle_cfg())
    for key in (
        "structure/precision",
        "structure/recall",
        "structure/f1",
        "label/acc_door",
        "label/acc_drawer",
        "label/acc_shelf",
        "segmentation/combined",
        "proposals/recall",
        "label/oracle_acc_shelf",
    ):
        assert m[key] == pytest.approx(1.0), key
    assert m["proposals/pool_size"] == 5
    # where the time goes: every stage's training and per-image seconds, adding up
    stages = ("edges", "lines", "proposer", "augment", "weighting", "objectness", "optimizer")
    assert all(m[f"time/train/{s}_s"] >= 0 for s in stages)
    assert sum(m[f"time/train/{s}_s"] for s in stages) <= m["time/train_s"] + 1e-6
    per_image = ("rectify", "edges", "lines", "proposer", "augment", "weighting", "selection")
    assert all(m[f"time/image/{s}_s"] >= 0 for s in (*per_image, "objectness"))
    out = capsys.readouterr().out
    assert "MLflow run:" in out and "100.0" in out
    client = MlflowClient(f"sqlite:///{tmp_path}/runs/mlflow.db")
    exp = client.get_experiment_by_name("oracle")
    (run,) = client.search_runs([exp.experiment_id])
    assert run.info.status == "FINISHED"
    assert run.data.metrics["structure/f1"] == 1.0
    hist = client.get_metric_history(run.info.run_id, "folds/structure/f1")
    assert sorted(h.step for h in hist) == [0, 1]
    assert run.data.params["protocol.folds"] == "2"
    assert run.data.tags["furniseg.version"]
    from furniseg.app.versions import library_versions

    # the numerical libraries behind the figures, so two runs can be checked as comparable
    for lib, ver in library_versions().items():
        assert run.data.tags[f"furniseg.lib.{lib}"] == ver, lib
    arts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"predictions_coco.json", "metrics.json", "config.json", "overlays"} <= arts
    # the folds' part files, merged as each fold ended, leave no empty folder behind
    assert not (tmp_path / "runs" / "outputs" / run.info.run_id / "parts").exists()


def test_failed_run_is_marked_failed_and_keeps_outputs(tmp_path, monkeypatch):
    from mlflow.tracking import MlflowClient

    from furniseg.app.experiment import run_experiment

    @R.OPTIMIZER.register("oracle_test_broken")
    class Broken(SelectCertain):
        calls = 0

        def select(self, pool, terms, moves, seed):
            Broken.calls += 1
            if Broken.calls > 1:
                raise RuntimeError("boom")
            return super().select(pool, terms, moves, seed)

    monkeypatch.chdir(tmp_path)
    cfg = oracle_cfg()
    cfg["optimizer"] = {"name": "oracle_test_broken"}
    with pytest.raises(RuntimeError, match="boom"):
        run_experiment(cfg)
    client = MlflowClient(f"sqlite:///{tmp_path}/runs/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("oracle").experiment_id])
    assert run.info.status == "FAILED"
    lines = (
        (tmp_path / "runs" / "outputs" / run.info.run_id / "predictions.jsonl")
        .read_text()
        .splitlines()
    )
    assert len(lines) == 1  # the image finished before the error is kept


def test_run_page_shows_the_overall_figures_first(tmp_path, monkeypatch):
    """The run's description (``mlflow.note.content``, shown above the metrics on the run
    page) read back from a real sqlite store: it begins with the overall figures, this
    run's row of the paper's table, and the per-fold table comes after."""
    from mlflow.tracking import MlflowClient

    from furniseg.app.experiment import run_experiment

    monkeypatch.chdir(tmp_path)
    cfg = oracle_cfg()
    cfg["data"]["n"] = 6  # 3 test images per fold
    run_experiment(cfg)
    client = MlflowClient(f"sqlite:///{tmp_path}/runs/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("oracle").experiment_id])
    note = run.data.tags["mlflow.note.content"]
    lines = note.splitlines()
    assert lines[0].startswith("**Overall**: 6 test image(s) of 2 fold(s)")
    header, _, ours = lines[2:5]
    assert header.split("|")[2:9] == [
        f" {h} " for h in ("precision", "recall", "F1", "door", "drawer", "shelf", "combined")
    ]
    assert ours.startswith("| **furniseg oracle_test_select, RGB** | **100.0** |")
    assert ours.count("**100.0**") == 7  # the oracle scores 1 on every overall figure
    assert note.index("**Overall**") < note.index("**Per fold**")
    per_fold = lines[lines.index("| fold | precision | recall | F1 | label acc | combined |") :]
    assert [r.split("|")[1].strip() for r in per_fold[2:]] == ["0", "1"]
    # the metric keys stay as they were
    assert run.data.metrics["structure/f1"] == 1.0
    assert {h.step for h in client.get_metric_history(run.info.run_id, "folds/structure/f1")} == {
        0,
        1,
    }


def _stored_files(root):
    """Every file stored under ``root`` (symbolic links not followed, nor counted)."""
    import os
    from pathlib import Path

    for folder, _, names in os.walk(root):
        for name in names:
            p = Path(folder) / name
            if not p.is_symlink():
                yield p


def test_each_output_is_stored_once(tmp_path, monkeypatch):
    """A run's outputs (pictures, predictions, metrics, the model of protocol=full) are
    written once, into the run's MLflow artifacts, and still found at the documented
    runs/outputs/<run id>/ and runs/models/<run id>/ (links to them)."""
    import hashlib
    from collections import Counter

    from mlflow.tracking import MlflowClient

    from furniseg.app.experiment import run_experiment
    from furniseg.app.model import MODEL_FILE, load_model

    monkeypatch.chdir(tmp_path)
    run_experiment(oracle_cfg())
    full = oracle_cfg()
    full["protocol"] = {"name": "full"}
    run_experiment(full)
    client = MlflowClient(f"sqlite:///{tmp_path}/runs/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("oracle").experiment_id])
    by_protocol = {r.data.tags["furniseg.protocol"]: r.info.run_id for r in runs}
    cv, trained = by_protocol["cv"], by_protocol["full"]

    stored = [p for p in _stored_files(tmp_path / "runs") if p.name != "mlflow.db"]
    copies = Counter((p.name, hashlib.sha256(p.read_bytes()).hexdigest()) for p in stored)
    assert stored and max(copies.values()) == 1, [k for k, n in copies.items() if n > 1]

    out = tmp_path / "runs" / "outputs" / cv
    for rel in ("predictions.jsonl", "predictions_coco.json", "metrics.json", "config.json"):
        assert (out / rel).is_file(), rel
    overlays = sorted(p.name for p in (out / "overlays").iterdir())
    assert overlays
    logged = {a.path for a in client.list_artifacts(cv, "overlays")}
    assert logged == {f"overlays/{n}" for n in overlays}  # the same files, seen by MLflow
    assert "predictions.jsonl" in {a.path for a in client.list_artifacts(cv)}

    model_dir = tmp_path / "runs" / "models" / trained
    assert (model_dir / MODEL_FILE).is_file()
    assert {a.path for a in client.list_artifacts(trained, "model")} >= {f"model/{MODEL_FILE}"}
    assert load_model(trained).model_dir_ == str(model_dir)
