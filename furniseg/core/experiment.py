"""One experiment: load data, train per fold, segment the test images, evaluate, log.

Outputs are written as they are produced (``runs/outputs/<run id>/``) and logged as
artifacts at the end, also when the run fails or is interrupted.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from furniseg.core import evaluation as ev
from furniseg.core import registry as R
from furniseg.core import visualize as vis
from furniseg.core.errors import ConfigError, interrupt_in
from furniseg.core.parallel import ordered_map
from furniseg.core.pipeline import Pipeline
from furniseg.core.results import coco_results, element_records
from furniseg.core.summary import summary_table
from furniseg.core.tracking import Run, flatten, hydra_overrides, sweep_parent_id
from furniseg.core.types import Prediction, Sample


def load_samples(node: Mapping[str, Any] | None, where: str) -> list[Sample]:
    if not node:
        raise ConfigError(f"{where}: no dataset configured (e.g. {where}=coco {where}.root=DIR)")
    return R.DATASETS.build(node, where=where).load()


def cv_folds(n: int, k: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """k folds fixed by seed: a seeded permutation cut into k nearly equal parts."""
    if k < 2:
        raise ConfigError(f"protocol.folds: need at least 2 folds, got {k}")
    if n < k:
        raise ConfigError(
            f"protocol.folds: {k} folds need at least {k} images, the dataset has {n}"
        )
    perm = np.random.default_rng(seed).permutation(n)
    parts = np.array_split(perm, k)
    return [
        (np.sort(np.concatenate(parts[:i] + parts[i + 1 :])), np.sort(parts[i])) for i in range(k)
    ]


def splits(cfg: Mapping[str, Any]) -> Iterator[tuple[list[Sample], list[Sample]]]:
    protocol = cfg["protocol"]
    name = protocol.get("name", "cv")
    data = load_samples(cfg.get("data"), "data")
    if name == "cv":
        for tr, te in cv_folds(len(data), int(protocol.get("folds", 4)), int(cfg.get("seed", 0))):
            yield [data[i] for i in tr], [data[i] for i in te]
    elif name == "transfer":
        yield data, load_samples(cfg.get("test_data"), "test_data")
    elif name == "full":
        yield data, []
    else:
        raise ConfigError(f"protocol.name: unknown protocol {name!r}; one of: cv, transfer, full")


def score_prediction(sample: Sample, pred: Prediction, pipe: Pipeline) -> ev.Counts:
    e = pred.elements
    c = ev.evaluate_image(e.boxes, e.labels, sample.boxes, sample.labels)
    front = pred.front
    c.prop_initial_hits = ev.proposal_hits(pred.pool.boxes[: pred.pool.n_initial], front.gt_boxes)
    c.prop_hits = ev.proposal_hits(pred.pool.boxes, front.gt_boxes)
    c.pool_sizes = [len(pred.pool)]
    if len(front.gt_boxes):
        oracle = pipe.plugins["weighting"].weigh(front, front.gt_boxes)
        c.oracle_confusion = ev.oracle_counts(front.gt_labels, oracle.probs.argmax(axis=1))
    c += ev.edge_counts(pred.edges.binary, front.gt_boxes)
    return c


class Recorder:
    """Per-image outputs, written as each image finishes."""

    def __init__(self, out: Path, n_pictures: int, n_traces: int) -> None:
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        self.pred_file = (out / "predictions.jsonl").open("a")
        self.n_pictures, self.n_traces = n_pictures, n_traces
        self.fold_pictures = 0
        self.traces: list[tuple[str, list[float]]] = []
        self.per_image_s: list[float] = []
        self.stage_s: dict[str, list[float]] = {}
        self.sampler: list[tuple[float, float]] = []

    def new_fold(self) -> None:
        self.fold_pictures = 0

    def add(self, fold: int, sample: Sample, pred: Prediction) -> None:
        e = pred.elements
        rec = {
            "fold": fold,
            "image_id": sample.id,
            "file_name": sample.file_name,
            "results": coco_results(e),
            "elements": element_records(e),
            "timings": pred.timings,
        }
        self.pred_file.write(json.dumps(rec) + "\n")
        self.pred_file.flush()
        self.per_image_s.append(pred.timings.get("total", 0.0))
        for stage, secs in pred.timings.items():
            if stage != "total":
                self.stage_s.setdefault(stage, []).append(float(secs))
        info = pred.selection.info
        if "proposals_per_s" in info:
            self.sampler.append(
                (float(info["proposals_per_s"]), float(info.get("acceptance", 0.0)))
            )
        if self.fold_pictures < self.n_pictures:
            self.fold_pictures += 1
            stem = f"fold{fold}_{sample.stem}"
            vis.save_png(
                self.out / "overlays" / f"{stem}.png",
                vis.overlay(sample.rgb, sample.boxes, sample.labels, e.quads, e.labels),
            )
            vis.save_png(
                self.out / "proposals" / f"{stem}.png",
                vis.pool_picture(pred.front.rgb, pred.edges.strength, pred.pool.boxes),
            )
            if len(self.traces) < self.n_traces * (fold + 1) and "trace" in info:
                self.traces.append((stem, list(map(float, info["trace"]))))

    def close(self) -> None:
        self.pred_file.close()


def run_experiment(cfg: Mapping[str, Any], stream: Any = None) -> dict[str, float]:
    """Run the configured protocol, log it to MLflow, print the summary; return the metrics."""
    stream = stream or sys.stdout
    cfg = R.to_plain(cfg)
    Pipeline(cfg)  # validate every plugin before any data is touched
    t_start = time.perf_counter()
    tr = cfg.get("tracking", {}) or {}
    overrides = hydra_overrides()
    run = Run(
        tr.get("uri"),
        tr.get("experiment", "furniseg"),
        name=" ".join(overrides) or "default",
        tags={
            "furniseg.overrides": " ".join(overrides)[:5000],
            "furniseg.protocol": cfg["protocol"]["name"],
        },
        parent_id=sweep_parent_id(),
    )
    out = Path.cwd() / "runs" / "outputs" / run.id
    rec = Recorder(
        out,
        int(cfg.get("artifacts", {}).get("overlays", 6)),
        int(cfg.get("artifacts", {}).get("traces", 3)),
    )
    status = "FAILED"
    try:
        run.log_params(flatten(cfg))
        (out / "config.json").write_text(json.dumps(cfg, indent=2))
        result = _run_folds(cfg, run, rec)
        result["time/total_s"] = time.perf_counter() - t_start
        result["resources/peak_rss_mb"] = peak_rss_mb()
        run.log_metrics(result)
        (out / "metrics.json").write_text(json.dumps(result, indent=2, sort_keys=True))
        status = "FINISHED"
        print(summary_table(result, cfg, run.id), file=stream)
        return result
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    except Exception as exc:
        if interrupt_in(exc):  # Ctrl-C inside compiled code arrives as a SystemError
            status = "KILLED"
            raise KeyboardInterrupt from exc
        raise
    finally:
        rec.close()
        _write_final_artifacts(rec, out)
        try:
            run.log_artifacts(out)
        finally:
            run.end(status)


def _run_folds(cfg: dict[str, Any], run: Run, rec: Recorder) -> dict[str, float]:
    from furniseg.core.progress import progress

    all_counts = ev.Counts()
    train_s: list[float] = []
    fit_stage_s: dict[str, list[float]] = {}
    n_jobs = int(cfg.get("n_jobs", 1))
    last_pipe = None
    for fold, (train, test) in enumerate(splits(cfg)):
        pipe = Pipeline(cfg)
        t0 = time.perf_counter()
        pipe.fit(train)
        train_s.append(time.perf_counter() - t0)
        for stage, secs in pipe.fit_seconds_.items():
            fit_stage_s.setdefault(stage, []).append(secs)
        last_pipe = pipe
        rec.new_fold()
        fold_counts = ev.Counts()
        preds = predict_many(pipe, test, n_jobs)
        for sample, pred in progress(
            zip(test, preds, strict=True), total=len(test), desc=f"fold {fold}"
        ):
            rec.add(fold, sample, pred)
            fold_counts += score_prediction(sample, pred, pipe)
        fm = ev.metrics(fold_counts) if test else {}
        fm["time/train_s"] = train_s[-1]
        run.log_metrics(fm, step=fold, prefix="folds/")
        all_counts += fold_counts
        np.save(rec.out / f"confusion_fold{fold}.npy", fold_counts.confusion)
    result = ev.metrics(all_counts) if all_counts.n_gt or all_counts.n_pred else {}
    result["time/train_s"] = float(np.mean(train_s)) if train_s else 0.0
    if rec.per_image_s:
        result["time/per_image_s"] = float(statistics.median(rec.per_image_s))
    # where the time goes: each stage's training seconds per fold (mean) and seconds per
    # image (median)
    for stage, secs in fit_stage_s.items():
        result[f"time/train/{stage}_s"] = float(np.mean(secs))
    for stage, secs in rec.stage_s.items():
        result[f"time/image/{stage}_s"] = float(statistics.median(secs))
    if rec.sampler:
        result["sampler/proposals_per_s"] = float(np.mean([s[0] for s in rec.sampler]))
        result["sampler/acceptance"] = float(np.mean([s[1] for s in rec.sampler]))
    np.save(rec.out / "confusion.npy", all_counts.confusion)
    if all_counts.n_gt:
        vis.confusion_png(rec.out / "confusion.png", all_counts.confusion, "labels of detected IEs")
    if all_counts.oracle_confusion.sum():
        vis.confusion_png(
            rec.out / "confusion_oracle.png",
            all_counts.oracle_confusion,
            "oracle (true rectangles)",
        )
    if cfg["protocol"].get("name") == "full" and last_pipe is not None:
        from furniseg.core.model import save_model

        model_dir = Path(cfg["protocol"].get("out") or (Path.cwd() / "runs" / "models" / run.id))
        save_model(last_pipe, model_dir)
        run.log_artifacts(model_dir, "model")
        run.set_tags({"furniseg.model_dir": str(model_dir)})
    return result


def peak_rss_mb() -> float:
    """Peak resident memory of this process, or of its largest finished worker (n_jobs > 1),
    in MiB (Linux reports ru_maxrss in KiB)."""
    import resource

    kib = max(
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
    )
    return kib / 1024.0


def _predict(pipe: Pipeline, sample: Sample) -> Prediction:
    return pipe.predict(sample)


def predict_many(pipe: Pipeline, samples: Sequence[Sample], n_jobs: int) -> Iterator[Prediction]:
    """Predictions in order; with ``n_jobs`` > 1 from worker processes that receive the
    fitted pipeline once per fold, not with every image."""
    return ordered_map(_predict, pipe, [(s,) for s in samples], n_jobs)


def _write_final_artifacts(rec: Recorder, out: Path) -> None:
    path = out / "predictions.jsonl"
    if not path.exists():
        return
    results = []
    for line in path.read_text().splitlines():
        if line.strip():
            results.extend(json.loads(line)["results"])
    (out / "predictions_coco.json").write_text(json.dumps(results))
    if rec.traces:
        vis.trace_png(out / "energy_traces.png", rec.traces)
