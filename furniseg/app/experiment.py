"""One experiment: load data, train per fold, segment the test images, evaluate, log.

Outputs are written as they are produced to ``runs/outputs/<run id>/``. With the
artifacts on this machine (the default sqlite store, a file store) that folder is a link to
the run's artifact folder, so each file is stored once and is the run's artifact as soon
as it is written; with a tracking server it is a plain folder, logged as artifacts at the
end, also when the run fails or is interrupted.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from furniseg.app import visualize as vis
from furniseg.app.parallel import WorkerDied, ordered_map, resolve_n_jobs, worker_death
from furniseg.app.results import coco_results, element_records, front_record, plane_record
from furniseg.app.signals import interrupt_in, terminated
from furniseg.app.summary import run_note, summary_table
from furniseg.app.tracking import Run, flatten, hydra_overrides, run_name, sweep_parent_id
from furniseg.core import evaluation as ev
from furniseg.core import registry as R
from furniseg.core.errors import ConfigError
from furniseg.core.geometry import quad_iou, whole_image_quad
from furniseg.core.pipeline import Pipeline
from furniseg.core.types import Prediction, Sample

NOTE_TAG = "mlflow.note.content"  # the run's description, shown at the top of its page
_MAX_NOTE = 8000  # MLflow's longest tag value


def load_samples(node: Mapping[str, Any] | None, where: str) -> list[Sample]:
    if not node:
        raise ConfigError(f"{where}: no dataset configured (e.g. {where}=coco {where}.root=DIR)")
    return R.DATA.build(node, where=where).load()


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


def cv_split(cfg: Mapping[str, Any]) -> tuple[list[Sample], list[tuple[np.ndarray, np.ndarray]]]:
    """Cross-validation's data and its folds' (train, test) indices."""
    data = load_samples(cfg.get("data"), "data")
    folds = cv_folds(len(data), int(cfg["protocol"].get("folds", 4)), int(cfg.get("seed", 0)))
    return data, folds


def splits(cfg: Mapping[str, Any]) -> Iterator[tuple[list[Sample], list[Sample]]]:
    protocol = cfg["protocol"]
    name = protocol.get("name", "cv")
    if name == "cv":
        data, folds = cv_split(cfg)
        for tr, te in folds:
            yield [data[i] for i in tr], [data[i] for i in te]
        return
    data = load_samples(cfg.get("data"), "data")
    if name == "transfer":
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
    if sample.front_quad is not None and pipe.finds_front:
        whole = whole_image_quad(sample.width, sample.height)
        found = [whole if q is None else q for q in (pred.front_quads or [None])]
        c.front_iou = [max(quad_iou(q, sample.front_quad) for q in found)]
    c += ev.robot_counts(
        ev.match(e.boxes, sample.boxes),
        e.labels,
        e.handles,
        e.hinges,
        sample.labels,
        sample.attrs,
        pred.geometry,
    )
    return c


def proposal_scores(pred: Prediction) -> np.ndarray | None:
    """Each proposal's weight for the sampler: its most likely label's probability times
    its objectness (None when the weighted pool is not the proposal pool, box for box)."""
    w = pred.weighted
    if len(w) != len(pred.pool):
        return None
    best = w.probs.max(axis=1) if len(w) else np.zeros(0)
    return best if w.objectness is None else best * w.objectness


@dataclass
class ImageRecord:
    """What the run keeps of one segmented test image; its pictures are on disk already."""

    line: str  # its line of predictions.jsonl (JSON, no newline)
    timings: dict[str, float]
    sampler: tuple[float, float] | None  # (proposals per second, acceptance)
    trace: tuple[str, list[float]] | None  # (picture stem, energy trace)


def image_record(
    out: Path, fold: int, sample: Sample, pred: Prediction, picture: bool, trace: bool
) -> ImageRecord:
    """The record of one image; with ``picture`` its overlay and proposal pictures are
    written to ``out`` and, with ``trace`` too, its energy trace kept for the trace plot."""
    e = pred.elements
    line = json.dumps(
        {
            "fold": fold,
            "image_id": sample.id,
            "file_name": sample.file_name,
            "results": coco_results(e, pred.geometry),
            "elements": element_records(e, pred.geometry),
            **({"front_plane": plane_record(pred.geometry)} if pred.geometry else {}),
            **front_record(pred),
            "timings": pred.timings,
        }
    )
    info = pred.selection.info
    sampler = None
    if "proposals_per_s" in info:
        sampler = (float(info["proposals_per_s"]), float(info.get("acceptance", 0.0)))
    kept = None
    if picture:
        stem = f"fold{fold}_{sample.stem}"
        vis.save_png(
            out / "overlays" / f"{stem}.png",
            vis.overlay(
                sample.rgb,
                sample.boxes,
                sample.labels,
                e.quads,
                e.labels,
                e.boxes,
                e.handles,
                e.hinges,
                pred.front_quads,
            ),
        )
        vis.save_png(
            out / "proposals" / f"{stem}.png",
            vis.pool_picture(
                pred.front.rgb,
                pred.edges.strength,
                pred.pool.boxes,
                proposal_scores(pred),
                pred.front.gt_boxes,
            ),
        )
        if trace and "trace" in info:
            kept = (stem, list(map(float, info["trace"])))
    return ImageRecord(line, dict(pred.timings), sampler, kept)


@dataclass
class FoldResult:
    """One fold, trained and tested: its training times, summed counts and image records
    (in test order), and the fitted pipeline when asked for."""

    train_s: float
    fit_stage_s: dict[str, float]
    counts: ev.Counts
    images: list[ImageRecord]
    pipe: Pipeline | None = None


def run_fold(
    cfg: dict[str, Any],
    fold: int,
    train: Sequence[Sample],
    test: Sequence[Sample],
    out: Path,
    pictures: tuple[int, int],
    keep_pipe: bool = False,
    show_progress: bool = True,
) -> FoldResult:
    """Fit a pipeline on ``train`` and segment, score and record ``test`` (images on
    ``cfg``'s ``n_jobs`` worker processes). ``pictures`` = (images pictured, traces kept):
    the fold's first images get pictures, the first of those with a trace keep it. Each
    image's line is also appended to :func:`fold_part` as it is made, so that a run
    stopped mid-fold keeps the fold's finished images (:func:`merge_parts`)."""
    from furniseg.app.progress import progress

    n_pictures, n_traces = pictures
    pipe = Pipeline(cfg)
    t0 = time.perf_counter()
    pipe.fit(train)
    train_s = time.perf_counter() - t0
    counts = ev.Counts()
    images: list[ImageRecord] = []
    preds: Iterator[tuple[Sample, Prediction]] = zip(
        test, predict_many(pipe, test, pipe.n_jobs), strict=True
    )
    if show_progress:
        preds = progress(preds, total=len(test), desc=f"fold {fold}")
    traces = 0
    part = fold_part(out, fold)
    part.parent.mkdir(parents=True, exist_ok=True)
    with part.open("w") as fh:
        for i, (sample, pred) in enumerate(preds):
            r = image_record(out, fold, sample, pred, i < n_pictures, traces < n_traces)
            fh.write(r.line + "\n")
            fh.flush()
            traces += r.trace is not None
            images.append(r)
            counts += score_prediction(sample, pred, pipe)
    return FoldResult(train_s, dict(pipe.fit_seconds_), counts, images, pipe if keep_pipe else None)


def fold_part(out: Path, fold: int) -> Path:
    """Where a fold's prediction lines are written while it runs (removed once the run has
    them in ``predictions.jsonl``)."""
    return out / "parts" / f"fold{fold}.jsonl"


def merge_parts(out: Path) -> int:
    """Append the whole lines of the fold part files a stopped run left behind to
    ``predictions.jsonl`` (those of images it does not have yet), in fold order, and remove
    them, and the ``parts`` folder once empty (as every finished fold leaves it); the number
    of lines added."""
    parts = sorted((out / "parts").glob("fold*.jsonl"), key=lambda p: int(p.stem[4:]))
    if not parts:
        _remove_if_empty(out / "parts")
        return 0
    path = out / "predictions.jsonl"
    have = set()
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                have.add((rec["fold"], rec["image_id"]))
    kept = 0
    with path.open("a") as fh:
        for part in parts:
            for line in part.read_text().splitlines(keepends=True):
                try:
                    rec = json.loads(line)
                except ValueError:  # a line cut short by the stop
                    continue
                if line.endswith("\n") and (rec["fold"], rec["image_id"]) not in have:
                    fh.write(line)
                    kept += 1
            part.unlink()
    _remove_if_empty(out / "parts")
    return kept


def _remove_if_empty(folder: Path) -> None:
    if folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()


def _lane_fold(
    held: tuple[dict[str, Any], list[Sample], Path, tuple[int, int]],
    fold: int,
    train: np.ndarray,
    test: np.ndarray,
) -> FoldResult:
    cfg, data, out, pictures = held
    return run_fold(
        cfg,
        fold,
        [data[i] for i in train],
        [data[i] for i in test],
        out,
        pictures,
        show_progress=False,
    )


def fold_lanes(cfg: Mapping[str, Any]) -> int:
    """How many folds run side by side: with ``protocol.parallel_folds`` (cross-validation
    only), one per core of ``n_jobs`` up to the number of folds; else 1."""
    protocol = cfg["protocol"]
    if protocol.get("name", "cv") != "cv" or not protocol.get("parallel_folds", False):
        return 1
    return max(1, min(resolve_n_jobs(int(cfg.get("n_jobs", 1))), int(protocol.get("folds", 4))))


class Recorder:
    """The run's per-image outputs, appended in fold and test order."""

    def __init__(self, out: Path, n_pictures: int, n_traces: int) -> None:
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        self.pred_file = (out / "predictions.jsonl").open("a")
        self.model_dir: Path | None = None  # where protocol=full saved its model
        self.pictures = (n_pictures, n_traces)
        self.traces: list[tuple[str, list[float]]] = []
        self.per_image_s: list[float] = []
        self.stage_s: dict[str, list[float]] = {}
        self.sampler: list[tuple[float, float]] = []
        self.fold_metrics: list[dict[str, float]] = []  # as logged under folds/

    def add(self, r: ImageRecord) -> None:
        self.pred_file.write(r.line + "\n")
        self.pred_file.flush()
        self.per_image_s.append(r.timings.get("total", 0.0))
        for stage, secs in r.timings.items():
            if stage != "total":
                self.stage_s.setdefault(stage, []).append(float(secs))
        if r.sampler is not None:
            self.sampler.append(r.sampler)
        if r.trace is not None:
            self.traces.append(r.trace)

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
        name=run_name(overrides, bool(cfg.get("depth", {}).get("enabled"))),
        tags={
            "furniseg.overrides": " ".join(overrides)[:5000],
            "furniseg.protocol": cfg["protocol"]["name"],
        },
        parent_id=sweep_parent_id(),
    )
    out = Path.cwd() / "runs" / "outputs" / run.id
    in_store = run.link_artifacts(out)  # else written here and logged at the end
    rec = Recorder(
        out,
        int(cfg.get("artifacts", {}).get("overlays", 6)),
        int(cfg.get("artifacts", {}).get("traces", 3)),
    )
    status = "FAILED"
    try:
        run.log_params(flatten(cfg))
        (out / "config.json").write_text(json.dumps(cfg, indent=2))
        # n_jobs=-1: every core this run may use, its share of them in a sweep whose
        # launcher runs jobs side by side (app/parallel.py); the stages see the number
        n_jobs = resolve_n_jobs(int(cfg.get("n_jobs", 1)))
        run.set_tags({"furniseg.n_jobs": str(n_jobs)})
        result = _run_folds(dict(cfg, n_jobs=n_jobs), run, rec)
        result["time/total_s"] = time.perf_counter() - t_start
        result["resources/peak_rss_mb"] = peak_rss_mb()
        run.log_metrics(result)
        # the run page shows its description above the metrics, which MLflow lists in its
        # own order: the overall figures go there first
        note = run_note(result, rec.fold_metrics, cfg, len(rec.per_image_s), rec.model_dir)
        run.set_tags({NOTE_TAG: note[:_MAX_NOTE]})
        (out / "metrics.json").write_text(json.dumps(result, indent=2, sort_keys=True))
        status = "FINISHED"
        print(summary_table(result, cfg, run.id, rec.model_dir), file=stream)
        return result
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    except Exception as exc:
        # Ctrl-C inside compiled code arrives as a SystemError; after a SIGTERM, an error such
        # as a fold worker the same signal killed is part of the stop
        if interrupt_in(exc) or terminated(exc):
            status = "KILLED"
            raise KeyboardInterrupt from exc
        died = worker_death(exc)  # a fold's, a test image's or a training pool's worker
        if died is not None:
            raise WorkerDied(f"{died}; run {run.id} FAILED, finished images in {out}") from exc
        raise
    finally:
        rec.close()
        _write_final_artifacts(rec, out)
        try:
            if not in_store:
                run.log_artifacts(out)
        finally:
            run.end(status)


def _run_folds(cfg: dict[str, Any], run: Run, rec: Recorder) -> dict[str, float]:
    all_counts = ev.Counts()
    train_s: list[float] = []
    fit_stage_s: dict[str, list[float]] = {}
    last_pipe = None
    for fold, res in enumerate(_fold_results(cfg, rec)):
        train_s.append(res.train_s)
        for stage, secs in res.fit_stage_s.items():
            fit_stage_s.setdefault(stage, []).append(secs)
        last_pipe = res.pipe
        for r in res.images:
            rec.add(r)
        fold_part(rec.out, fold).unlink(missing_ok=True)
        fm = ev.metrics(res.counts) if res.images else {}
        fm["time/train_s"] = res.train_s
        run.log_metrics(fm, step=fold, prefix="folds/")
        rec.fold_metrics.append(fm)
        all_counts += res.counts
        np.save(rec.out / f"confusion_fold{fold}.npy", res.counts.confusion)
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
        from furniseg.app.model import save_model

        chosen = cfg["protocol"].get("out")
        model_dir = Path(chosen) if chosen else Path.cwd() / "runs" / "models" / run.id
        # runs/models/<run id> is a link to the run's artifact "model" where it can be; a
        # folder of protocol.out is the user's own copy, and logged as the artifact too
        linked = not chosen and run.link_artifacts(model_dir, "model")
        save_model(last_pipe, model_dir)
        if not linked:
            run.log_artifacts(model_dir, "model")
        run.set_tags({"furniseg.model_dir": str(model_dir)})
        rec.model_dir = model_dir
    return result


def _fold_results(cfg: dict[str, Any], rec: Recorder) -> Iterator[FoldResult]:
    """Every fold's result in fold order: with :func:`fold_lanes` > 1 from that many
    worker processes, each running whole folds with its share of ``n_jobs`` (one process
    per fold keeps both cores busy where one fold alone leaves one idle: its serial
    stretches, its workers' start-up; the result does not change); else one fold at a
    time in this process, on ``n_jobs`` cores."""
    lanes = fold_lanes(cfg)
    if lanes <= 1:
        keep = cfg["protocol"].get("name") == "full"  # its model is saved
        for fold, (train, test) in enumerate(splits(cfg)):
            yield run_fold(cfg, fold, train, test, rec.out, rec.pictures, keep_pipe=keep)
        return
    from furniseg.app.progress import progress

    data, folds = cv_split(cfg)
    lane_cfg = dict(cfg, n_jobs=max(1, resolve_n_jobs(int(cfg.get("n_jobs", 1))) // lanes))
    results = ordered_map(
        _lane_fold,
        (lane_cfg, data, rec.out, rec.pictures),
        [(fold, tr, te) for fold, (tr, te) in enumerate(folds)],
        lanes,
        finish_in_hand=False,
        what="fold",
    )
    yield from progress(results, total=len(folds), desc=f"folds ({lanes} at a time)")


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
    return ordered_map(_predict, pipe, [(s,) for s in samples], n_jobs, what="test image")


def _write_final_artifacts(rec: Recorder, out: Path) -> None:
    merge_parts(out)  # a stopped run's unfinished folds: their finished images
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
