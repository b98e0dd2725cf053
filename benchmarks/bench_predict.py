"""Per-image parallelism of a fitted pipeline: serial vs worker processes, and how the
pipeline reaches the workers.

    python benchmarks/bench_predict.py [--train 40] [--test 40] [--jobs 2] [--depth on]

Fits the configured pipeline (``+energy=full``) on ``--train`` built-in images, then
predicts ``--test`` others three ways, side by side in one run: in this process; with
joblib shipping the pipeline with every task batch (how ``predict_many`` worked before
``app.parallel``); and with ``app.parallel.ordered_map``, whose spawned workers receive
the pipeline once. Prints wall seconds, images per second, the speed-up over serial and
the pickled pipeline's size, and checks that all three give the same elements.
"""

from __future__ import annotations

import argparse
import os
import pickle
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from furniseg.app.config import compose  # noqa: E402
from furniseg.app.experiment import predict_many  # noqa: E402
from furniseg.core.pipeline import Pipeline  # noqa: E402
from furniseg.core.registry import DATA  # noqa: E402


def via_joblib(pipe: Pipeline, samples: list, n_jobs: int) -> list:  # noqa: ANN001
    from joblib import Parallel, delayed

    par = Parallel(n_jobs=n_jobs, return_as="generator")
    return list(par(delayed(pipe.predict)(s) for s in samples))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", type=int, default=40)
    ap.add_argument("--test", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--depth", default="on", choices=["on", "off"])
    args = ap.parse_args()
    cfg = compose(["+energy=full", f"depth={args.depth}"])
    data = DATA.build(cfg["data"] | {"n": args.train + args.test}).load()
    t0 = time.perf_counter()
    pipe = Pipeline(cfg).fit(data[: args.train])
    print(f"fitted on {args.train} images in {time.perf_counter() - t0:.0f} s; pickled "
          f"pipeline {len(pickle.dumps(pipe)) / 1e6:.1f} MB")  # fmt: skip
    test = data[args.train :]
    ways = {
        "serial (this process)": lambda: [pipe.predict(s) for s in test],
        f"joblib, pipeline with every batch, {args.jobs} jobs": lambda: via_joblib(
            pipe, test, args.jobs
        ),
        f"ordered_map, pipeline once per worker, {args.jobs} jobs": lambda: list(
            predict_many(pipe, test, args.jobs)
        ),
    }
    results, secs = {}, {}
    for name, run in ways.items():
        t0 = time.perf_counter()
        results[name] = run()
        secs[name] = time.perf_counter() - t0
    base = secs["serial (this process)"]
    print(f"\n{'way':<52} {'wall s':>7} {'img/s':>6} {'x serial':>8}")
    for name, s in secs.items():
        print(f"{name:<52} {s:7.1f} {len(test) / s:6.2f} {base / s:8.2f}")
    ref = results["serial (this process)"]
    for name, preds in results.items():
        same = all(
            np.array_equal(a.elements.boxes, b.elements.boxes)
            and np.array_equal(a.elements.labels, b.elements.labels)
            for a, b in zip(ref, preds, strict=True)
        )
        assert same, f"{name}: elements differ from the serial run"
    print("all three give the same elements")


if __name__ == "__main__":
    main()
