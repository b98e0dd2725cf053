"""A second proposal round: the halves of the boxes the objectness trusts, scored by it.

    python benchmarks/bench_second_round.py [--n 160] [--folds 4] [--only 0,1,2,3]
                                            [--depth on] [--above 0.8,0.9,0.95]
                                            [--models DIR] [--set KEY=VALUE ...]

The main job's cross-validation (``+energy=full depth=DEPTH``, folds fixed by the seed):
each fold's pipeline is fitted on its training images (or loaded from ``--models DIR``,
where it is saved after fitting), then every test front is segmented as the pipeline does
it, and again once per threshold T of ``--above``: the left/right and top/bottom halves of
every pool box whose objectness exceeds T join the pool (each at least ``proposer.min_size``
of the front's longer side on both sides, and with IoU at most ``augment.max_iou`` with
every pool box and every earlier half, as augmentation adds boxes). The extended pool is
re-weighed, its objectness scored afresh (the second stage reads the new boxes' relations
too), and selected with the same chain seed. Printed per fold and over all folds: boxes
added per front, true elements with a pool box at IoU > 0.65, precision, recall, F1 and
combined of the selection (the image frame, as the run's metrics). The unchanged pools give
the main job's own figures. docs/objectness.md has the measurement.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from furniseg.app.config import compose
from furniseg.app.experiment import cv_split
from furniseg.app.model import load_model, save_model
from furniseg.core import evaluation as ev
from furniseg.core.geometry import box_iou, front_to_image
from furniseg.core.pipeline import Pipeline, image_seed
from furniseg.core.types import N_LABELS


def trusted_halves(
    boxes: np.ndarray, objectness: np.ndarray, above: float, min_side: float, max_iou: float
) -> np.ndarray:
    """(M, 4) the left/right and top/bottom halves of every box with objectness > ``above``,
    each at least ``min_side`` px wide and high, with IoU <= ``max_iou`` against every box
    of ``boxes`` and every half kept before it."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x0, y0, x1, y1 = boxes[np.asarray(objectness) > above].T
    xm, ym = (x0 + x1) / 2, (y0 + y1) / 2
    # box by box: its left, right, top and bottom half
    cand = np.stack(
        [
            np.stack(c, axis=1)
            for c in ((x0, y0, xm, y1), (xm, y0, x1, y1), (x0, y0, x1, ym), (x0, ym, x1, y1))
        ],
        axis=1,
    ).reshape(-1, 4)
    w, h = cand[:, 2] - cand[:, 0], cand[:, 3] - cand[:, 1]
    cand = cand[(w >= min_side) & (h >= min_side)]
    if len(cand) and len(boxes):
        cand = cand[box_iou(cand, boxes).max(axis=1) <= max_iou]
    kept: list[np.ndarray] = []
    for b in cand:
        if not kept or box_iou(b[None], np.array(kept)).max() <= max_iou:
            kept.append(b)
    return np.array(kept, dtype=np.float64).reshape(-1, 4)


def _select(pipe: Pipeline, front, w, sample) -> ev.Counts:  # noqa: ANN001
    """The selection on weighted pool ``w`` of ``sample``'s front, scored in the image frame."""
    seed = image_seed(pipe.seed, sample.id)
    sel = pipe.plugins["optimizer"].select(w, pipe.terms, pipe.moves, seed)
    rect = sel.entries // N_LABELS
    labels = (sel.entries % N_LABELS).astype(np.int64)
    _, image_boxes = front_to_image(w.boxes[rect].reshape(-1, 4), front.H)
    return ev.evaluate_image(image_boxes, labels, sample.boxes, sample.labels)


def _row(name: str, c: ev.Counts, hits: int, added: float) -> str:
    m = ev.metrics(c)
    return (
        f"{name:>12} {added:8.0f} {hits:6d}/{c.n_gt:<5d} {100 * m['structure/precision']:6.1f} "
        f"{100 * m['structure/recall']:6.1f} {100 * m['structure/f1']:6.1f} "
        f"{100 * m['segmentation/combined']:9.1f}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=160)
    ap.add_argument("--folds", type=int, default=4)
    ap.add_argument("--only", default="", help="comma-separated folds to run (default: all)")
    ap.add_argument("--depth", default="on", choices=["on", "off"])
    ap.add_argument("--above", default="0.8,0.9,0.95", help="objectness thresholds T")
    ap.add_argument("--models", default="", help="folder for the fitted fold pipelines")
    ap.add_argument("--set", nargs="*", default=[], help="extra config overrides")
    args = ap.parse_args(argv)
    cfg = compose(
        ["+energy=full", f"depth={args.depth}", f"data.n={args.n}", f"protocol.folds={args.folds}"]
        + args.set
    )
    data, folds = cv_split(cfg)
    only = [int(f) for f in args.only.split(",")] if args.only else list(range(len(folds)))
    above = [float(t) for t in args.above.split(",") if t]
    min_side = float(cfg["proposer"].get("min_size", 0.064)) * int(cfg["front"]["long_side"])
    max_iou = float(cfg["augment"].get("max_iou", 0.85))
    names = ["pool", *(f"> {t:g}" for t in above)]
    total = {k: ev.Counts() for k in names}
    hits_all = dict.fromkeys(names, 0)
    added_all: dict[str, list[int]] = {k: [] for k in names}
    head = f"{'halves of':>12} {'added':>8} {'pool hits':>12} {'P':>6} {'R':>6} {'F1':>6} {'combined':>9}"
    for fold in only:
        train, test = folds[fold]
        model = Path(args.models) / f"fold{fold}" if args.models else None
        t0 = time.perf_counter()
        if model is not None and model.exists():
            pipe = load_model(str(model))
        else:
            pipe = Pipeline(cfg).fit([data[i] for i in train])
            if model is not None:
                save_model(pipe, str(model))
        print(f"fold {fold}: pipeline ready in {time.perf_counter() - t0:.0f} s", flush=True)
        counts = {k: ev.Counts() for k in names}
        hits = dict.fromkeys(names, 0)
        added: dict[str, list[int]] = {k: [] for k in names}
        for i in test:
            sample = data[i]
            front = pipe.front(sample)
            edges, boxes = pipe.proposals(front)
            base = pipe.weigh(front, edges, boxes)
            obj = np.ones(len(boxes)) if base.objectness is None else base.objectness
            for k, t in zip(names, [None, *above], strict=True):
                extra = np.zeros((0, 4))
                if t is not None:
                    extra = trusted_halves(boxes, obj, t, min_side, max_iou)
                pool = np.concatenate([boxes, extra]) if len(extra) else boxes
                w = base if t is None else pipe.weigh(front, edges, pool)
                counts[k] += _select(pipe, front, w, sample)
                hits[k] += ev.proposal_hits(pool, front.gt_boxes)
                added[k].append(len(extra))
        print(head)
        for k in names:
            print(_row(k, counts[k], hits[k], float(np.mean(added[k]))))
            total[k] += counts[k]
            hits_all[k] += hits[k]
            added_all[k] += added[k]
    if len(only) > 1:
        print(f"all of folds {','.join(map(str, only))}:")
        print(head)
        for k in names:
            print(_row(k, total[k], hits_all[k], float(np.mean(added_all[k]))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
