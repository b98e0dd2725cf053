"""The objectness's boosted trees: scikit-learn's class-weighted HGB vs ``BinnedBoosting``.

    python benchmarks/bench_boosting.py [--rows 20000] [--features 120] [--repeats 3]
                                        [--pools /tmp/furniseg_bench_pools.pkl]
                                        [--threads 2]

Both fit the objectness's default ensemble (300 iterations, 63 leaves, min leaf 20, one
thread) on the same rows, alternating, ``--repeats`` times each: the side-by-side fit
seconds (median), the held-out AUC of each and the correlation of their scores. The rows
are synthetic (``--features`` columns, ~15 % positives as in real pools, a few
low-cardinality columns) unless ``--pools`` names a ``bench_objectness.py --save`` file,
whose pools' cues (the plain objectness features, depth on) are used instead -- rows of the
same images on both sides of the split, so there the AUC only compares the two models.
``--threads N`` also fits ``BinnedBoosting`` in N OpenMP threads, in the same alternation,
and says whether its scores equal the one-thread fit's (run it once on a quiet machine and
once beside another job: the objectness fits on one thread because of the second).
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import time

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import roc_auc_score
from threadpoolctl import threadpool_limits

from furniseg.plugins.objectness.binned import BinnedBoosting

PARAMS = {
    "max_iter": 300,
    "learning_rate": 0.1,
    "max_leaf_nodes": 63,
    "min_samples_leaf": 20,
    "early_stopping": False,
    "random_state": 0,
}


def synthetic(n: int, f: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, f)).astype(np.float32)
    x[:, : f // 10] = np.round(x[:, : f // 10])  # counts, flags
    z = x[:, f // 10] + 0.6 * x[:, f // 10 + 1] * x[:, f // 10 + 2] + 0.3 * x[:, :4].sum(1)
    return x, (z + rng.normal(size=n) > 1.5).astype(np.int64)


def from_pools(path: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    from furniseg.app.config import compose
    from furniseg.core.pipeline import Pipeline
    from furniseg.core.registry import DATA
    from furniseg.plugins.objectness.learned import features, iou_to_truth

    with open(path, "rb") as fh:
        items = {int(it["id"]): it for it in pickle.load(fh)}
    cfg = compose(["+energy=full", "depth=on"])
    pipe = Pipeline(cfg)
    xs, ys = [], []
    for s in DATA.build(cfg["data"] | {"n": max(items) + 1}).load():
        if int(s.id) not in items:
            continue
        f = pipe.front(s)
        boxes = items[int(s.id)]["weighted"].boxes
        xs.append(features(f, boxes, True))
        ys.append(iou_to_truth(boxes, f.gt_boxes) > 0.65)
        if sum(len(y) for y in ys) >= 2 * n:
            break
    x, y = np.concatenate(xs).astype(np.float32), np.concatenate(ys).astype(np.int64)
    keep = np.random.default_rng(0).permutation(len(y))[: 2 * n]
    return x[keep], y[keep]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=20000, help="training rows (as many held out)")
    ap.add_argument("--features", type=int, default=120)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--pools", default="")
    ap.add_argument("--threads", type=int, default=1, help="also BinnedBoosting in N threads")
    args = ap.parse_args()
    if args.pools:
        x, y = from_pools(args.pools, args.rows)
    else:
        x, y = synthetic(2 * args.rows, args.features, 0)
    n = len(y) // 2
    xtr, ytr, xte, yte = x[:n], y[:n], x[n:], y[n:]
    print(f"{n} training rows x {x.shape[1]} features, {ytr.mean():.3f} positive "
          f"({'pools ' + args.pools if args.pools else 'synthetic'})")  # fmt: skip
    # name: (model, OpenMP threads of its fit)
    makers = {
        "HGB, class_weight=balanced": (
            lambda: HistGradientBoostingClassifier(class_weight="balanced", **PARAMS),
            1,
        ),
        "BinnedBoosting (balanced)": (lambda: BinnedBoosting(**PARAMS), 1),
    }
    if args.threads > 1:
        makers[f"BinnedBoosting, {args.threads} threads"] = (
            lambda: BinnedBoosting(**PARAMS),
            args.threads,
        )
    secs: dict[str, list[float]] = {k: [] for k in makers}
    scores: dict[str, np.ndarray] = {}
    for _ in range(args.repeats):
        for name, (make, threads) in makers.items():  # alternating: all see the same load
            with threadpool_limits(threads):
                t0 = time.perf_counter()
                clf = make().fit(xtr, ytr)
                secs[name].append(time.perf_counter() - t0)
            with threadpool_limits(1):
                scores[name] = clf.predict_proba(xte)[:, 1]
    print(f"\n{'model':<28} {'fit s (median)':>14} {'AUC':>7} {'mean score':>10}")
    for name in makers:
        print(f"{name:<28} {statistics.median(secs[name]):14.2f} "
              f"{roc_auc_score(yte, scores[name]):7.4f} {scores[name].mean():10.3f}")  # fmt: skip
    ref, ours, *threaded = makers
    a, b = scores[ref], scores[ours]
    ratio = statistics.median(secs[ref]) / statistics.median(secs[ours])
    print(f"\nspeed-up {ratio:.2f}x; score correlation {np.corrcoef(a, b)[0, 1]:.4f}, "
          f"max |difference| {np.abs(a - b).max():.3f}")  # fmt: skip
    for name in threaded:
        ratio = statistics.median(secs[ours]) / statistics.median(secs[name])
        same = np.array_equal(scores[ours], scores[name])
        print(f"{name}: {ratio:.2f}x the one-thread fit's speed, scores identical: {same}")


if __name__ == "__main__":
    main()
