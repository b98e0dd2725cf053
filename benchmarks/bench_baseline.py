"""The baseline [26] (optimizer=pohlen) against rjMCMC (optimizer=rjmcmc), side by side.

    python benchmarks/bench_baseline.py [--n 40] [--folds 2] [--weighting shape_only]
                                        [--energy full] [--depth off] [--sweep SEEDS]
                                        [--confidence C]

Built-in synthetic dataset, k-fold cross-validation (folds fixed by seed 0, as the
experiment runner makes them). In each fold both pipelines -- the real ``Pipeline`` from
``compose(["+energy=...", "optimizer=..."])``, identical but for the optimizer -- are fit on
the training images and then segment every test image one after the other (interleaved, so
machine load hits both alike). Prints structure precision/recall/F1, label accuracies and
``segmentation/combined`` over all test images, the median seconds per image (whole
pipeline, and selection alone), the speed ratio, and the baseline's bounds on K against
the true count -- both the configured ones (packing over the confident hypotheses) and, on
the same weighted pools, the shape-only ones of ``confidence: 0`` (bounds alone, no chains).

``--sweep`` then re-runs the selection alone of both optimizers on the same weighted pools
for each schedule of ``SCHEDULES`` (F1, combined, median selection seconds per image),
so that each optimizer's schedule is chosen by its own F1-vs-length curve.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from furniseg.app.config import compose
from furniseg.app.experiment import cv_folds, score_prediction
from furniseg.core import evaluation as ev
from furniseg.core.energy import EnergyContext
from furniseg.core.geometry import front_to_image
from furniseg.core.pipeline import Pipeline, image_seed
from furniseg.core.registry import DATA, OPTIMIZER

ROWS = (("rjmcmc", "rjMCMC (2017)"), ("pohlen", "baseline [26]"))
ABLATIONS = (
    ("lowest_energy", "baseline, lowest-energy chain instead of the most modular"),
    ("oracle_k", "baseline, the chain with most true positives (oracle choice of K)"),
)


# (name, optimizer overrides): geometric schedules of decreasing length, each with and
# without the frozen stop (patience = temperatures without a new best energy).
SCHEDULES = (
    ("T1 a.97 x1000 (release-derived default)", {"steps_per_temp": 1000}),
    ("T1 a.97 x1000 patience 10", {"steps_per_temp": 1000, "patience": 10}),
    ("T1 a.95 x1000", {"steps_per_temp": 1000, "alpha": 0.95}),
    ("T1 a.97 x300", {"steps_per_temp": 300}),
    ("T1 a.97 x300 patience 10", {"steps_per_temp": 300, "patience": 10}),
    ("T1 a.90 x300", {"steps_per_temp": 300, "alpha": 0.9}),
    ("T1 a.97 x100", {"steps_per_temp": 100}),
)


def sweep(cached: dict, cfgs: dict, n_seeds: int) -> None:  # noqa: ANN001
    """Selection alone, per optimizer and schedule, on the pools the main run produced;
    F1 and combined are means over ``n_seeds`` chain seeds (seed noise is a few points)."""
    print(f"\nschedule sweep, selection alone on the same pools, {n_seeds} seeds "
          "(mean F1 / mean combined / median s per image):")  # fmt: skip
    print("| schedule | " + " | ".join(f"{t} F1 | comb | sel s" for _, t in ROWS) + " |")
    print("|" + " --- |" * (1 + 3 * len(ROWS)))
    for name, over in SCHEDULES:
        cells = []
        for opt, _ in ROWS:
            node = {k: v for k, v in dict(cfgs[opt]["optimizer"]).items()}
            optimizer = OPTIMIZER.build({**node, **over})
            f1, comb, secs = [], [], []
            for r in range(n_seeds):
                c = ev.Counts()
                for sample, pred, pipe in cached[opt]:
                    t = time.perf_counter()
                    sel = optimizer.select(pred.weighted, pipe.terms, pipe.moves,
                                           image_seed(pipe.seed + r, sample.id))  # fmt: skip
                    secs.append(time.perf_counter() - t)
                    c += chain_counts(sample, pred, sel.entries)
                m = ev.metrics(c)
                f1.append(m["structure/f1"])
                comb.append(m["segmentation/combined"])
            cells.append(f"{100 * np.mean(f1):.1f} | {100 * np.mean(comb):.1f} | "
                         f"{statistics.median(secs):.3f}")  # fmt: skip
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


def chain_counts(sample, pred, entries) -> ev.Counts:  # noqa: ANN001
    """Counts of one of the baseline's per-K answers, scored like the pipeline's output."""
    rect = np.asarray(entries, dtype=np.int64) // 3
    _, boxes = front_to_image(pred.weighted.boxes[rect].reshape(-1, 4), pred.front.H)
    return ev.evaluate_image(boxes, np.asarray(entries) % 3, sample.boxes, sample.labels)


def same_weighted_pool(a, b) -> bool:  # noqa: ANN001
    """Like for like: the same rectangles with the same weights and objectness."""
    if a.boxes.shape != b.boxes.shape or not np.array_equal(a.boxes, b.boxes):
        return False
    oa = np.ones(len(a)) if a.objectness is None else a.objectness
    ob = np.ones(len(b)) if b.objectness is None else b.objectness
    return bool(np.allclose(a.probs, b.probs) and np.allclose(oa, ob))


def bound_summary(title: str, rows: list[tuple[int, int, int, int, int]]) -> None:
    """rows: (K_min, K_max, chosen K, true K, confident set size) per image."""
    b = np.array(rows, dtype=np.float64)
    inside = np.mean((b[:, 0] <= b[:, 3]) & (b[:, 3] <= b[:, 1]))
    print(f"{title}: mean K_min {b[:, 0].mean():.1f}, K_max {b[:, 1].mean():.1f} vs true "
          f"{b[:, 3].mean():.1f}; chains/image {np.mean(b[:, 1] - b[:, 0] + 1):.1f}; true K inside "
          f"{100 * inside:.0f}%, below K_min {100 * np.mean(b[:, 3] < b[:, 0]):.0f}%, above K_max "
          f"{100 * np.mean(b[:, 3] > b[:, 1]):.0f}%; confident set {b[:, 4].mean():.0f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="synthetic images")
    ap.add_argument("--folds", type=int, default=2)
    ap.add_argument("--energy", default="full")
    ap.add_argument("--weighting", default=None, help="weighting option (default: config's)")
    ap.add_argument("--depth", default="off", choices=["on", "off"])
    ap.add_argument("--sweep", type=int, default=0, metavar="SEEDS",
                    help="then the schedule sweep over this many chain seeds")  # fmt: skip
    ap.add_argument("--confidence", type=float, default=None,
                    help="the baseline's optimizer.confidence (default: its YAML)")  # fmt: skip
    args = ap.parse_args()

    t0 = time.perf_counter()
    data = DATA.build({"name": "synthetic", "n": args.n}).load()
    print(f"{len(data)} synthetic images loaded in {time.perf_counter() - t0:.1f} s")
    extra = [f"+energy={args.energy}", f"depth={args.depth}"]
    if args.weighting:
        extra.append(f"weighting={args.weighting}")
    over = {
        "pohlen": [] if args.confidence is None else [f"optimizer.confidence={args.confidence}"]
    }
    cfgs = {opt: compose([*extra, f"optimizer={opt}", *over.get(opt, ())]) for opt, _ in ROWS}
    shape_only = OPTIMIZER.build({**dict(cfgs["pohlen"]["optimizer"]), "confidence": 0.0})

    counts = {opt: ev.Counts() for opt, _ in ROWS + ABLATIONS}
    bounds_s: list[float] = []
    total_s: dict[str, list[float]] = {opt: [] for opt, _ in ROWS}
    select_s: dict[str, list[float]] = {opt: [] for opt, _ in ROWS}
    proposals: dict[str, list[int]] = {opt: [] for opt, _ in ROWS}
    ratios: list[float] = []
    bounds: list[tuple[int, int, int, int, int]] = []  # K_min, K_max, chosen, true, |C|
    bounds0: list[tuple[int, int, int, int, int]] = []  # the same, shape-only bounds
    pool_sizes: list[int] = []
    pruned_sizes: list[int] = []
    same_pool: list[bool] = []  # did both optimizers get the same weighted pool?
    cached: dict[str, list] = {opt: [] for opt, _ in ROWS}  # (sample, prediction, pipeline)
    for fold, (tr, te) in enumerate(cv_folds(len(data), args.folds, seed=0)):
        pipes = {opt: Pipeline(cfgs[opt]).fit([data[i] for i in tr]) for opt, _ in ROWS}
        for i in te:
            s = data[i]
            per, pools = {}, {}
            for opt, _ in ROWS:
                pred = pipes[opt].predict(s)
                pools[opt] = pred.weighted
                counts[opt] += score_prediction(s, pred, pipes[opt])
                per[opt] = pred.timings["total"]
                total_s[opt].append(pred.timings["total"])
                select_s[opt].append(pred.timings["selection"])
                proposals[opt].append(int(pred.selection.info.get("proposals", 0)))
                if args.sweep:
                    cached[opt].append((s, pred, pipes[opt]))
                if opt == "pohlen" and "k_bounds" in pred.selection.info:
                    lo, hi = pred.selection.info["k_bounds"]
                    chosen = int(pred.selection.info.get("chosen_k", len(pred.elements)))
                    info = pred.selection.info
                    bounds.append((lo, hi, chosen, len(s.boxes), info["confident_size"]))
                    pool_sizes.append(info["pool_size"])
                    pruned_sizes.append(info["pruned_size"])
                    ctx = EnergyContext.from_pool(pred.weighted, max_elements=64)
                    lo0, hi0, *_, n0 = shape_only.bounds(ctx, image_seed(0, s.id))
                    bounds0.append((lo0, hi0, 0, len(s.boxes), n0))
                    bounds_s.append(float(info.get("bounds_seconds", 0.0)))
                    by_k = {k: chain_counts(s, pred, e) for k, e in info["entries_by_k"].items()}
                    low = min(info["energy_by_k"], key=info["energy_by_k"].__getitem__)
                    counts["lowest_energy"] += by_k[low]
                    counts["oracle_k"] += max(by_k.values(), key=lambda c: (c.tp, -c.n_pred))
            ratios.append(per["pohlen"] / max(per["rjmcmc"], 1e-9))
            same_pool.append(same_weighted_pool(pools["rjmcmc"], pools["pohlen"]))
        print(f"fold {fold}: {len(te)} test images done ({time.perf_counter() - t0:.0f} s)")

    keys = [("structure/precision", "prec"), ("structure/recall", "rec"),
            ("structure/f1", "F1"), ("label/acc_door", "door"), ("label/acc_drawer", "drawer"),
            ("label/acc_shelf", "shelf"), ("segmentation/combined", "combined")]  # fmt: skip
    print()
    print(f"energy={args.energy} depth={args.depth} weighting={cfgs['rjmcmc']['weighting']['name']}"
          f" folds={args.folds} test images={len(ratios)}")  # fmt: skip
    head = "| optimizer | " + " | ".join(k for _, k in keys)
    print(head + " | s/image | selection s/image | proposals/image |")
    print("|" + " --- |" * (len(keys) + 4))
    for opt, title in ROWS:
        m = ev.metrics(counts[opt])
        vals = " | ".join(f"{100 * m[k]:.1f}" if k in m else "-" for k, _ in keys)
        print(f"| {title} | {vals} | {statistics.median(total_s[opt]):.3f} | "
              f"{statistics.median(select_s[opt]):.3f} | {np.mean(proposals[opt]):,.0f} |")  # fmt: skip
    for key, title in ABLATIONS:
        m = ev.metrics(counts[key])
        vals = " | ".join(f"{100 * m[k]:.1f}" if k in m else "-" for k, _ in keys)
        print(f"| {title} | {vals} | | | |")
    print(f"both optimizers got the same weighted pool (boxes, p(l | r, I), objectness) on "
          f"{sum(same_pool)} of {len(same_pool)} test images")  # fmt: skip
    med = {opt: statistics.median(total_s[opt]) for opt, _ in ROWS}
    med_sel = {opt: statistics.median(select_s[opt]) for opt, _ in ROWS}
    print()
    print(
        f"speed ratio baseline/rjMCMC, whole pipeline: median of per-image ratios "
        f"{statistics.median(ratios):.2f}x, ratio of medians {med['pohlen'] / med['rjmcmc']:.2f}x"
    )
    print(
        f"speed ratio, selection alone (ratio of medians): "
        f"{med_sel['pohlen'] / med_sel['rjmcmc']:.2f}x   (paper: 1.9x)"
    )
    if bounds:
        b = np.array(bounds)
        print(f"baseline: chosen K {b[:, 2].mean():.1f} vs true {b[:, 3].mean():.1f}; pool "
              f"{np.mean(pool_sizes):.0f} rectangles, pruned {np.mean(pruned_sizes):.0f}; bounds + "
              f"pruning {statistics.median(bounds_s):.3f} s/image (median)")  # fmt: skip
        conf = cfgs["pohlen"]["optimizer"]["confidence"]
        bound_summary(f"bounds, confidence {conf}", bounds)
        bound_summary("bounds, shape only (confidence 0, same pools)", bounds0)
    if args.sweep:
        sweep(cached, cfgs, args.sweep)


if __name__ == "__main__":
    main()
