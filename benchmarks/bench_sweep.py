"""Wall time of one 4-job sweep (``+energy=cover,overlap,weight,full``) with the joblib
launcher and 1 vs 2 workers, each on a fresh local MLflow store, measured in one run.

    python benchmarks/bench_sweep.py [--n 8] [--folds 2] [--repeat 1] [--work quick|default]

``--work quick`` is the test suite's setting (no augmentation, a short annealing schedule:
a few seconds of work per job, so worker start-up dominates); ``--work default`` runs the
default pipeline and schedule, where the jobs' own work dominates.

The figures include what a user waits for: process start, the store's creation, the four
runs (train + segment + log) and the parent run's end. On a machine shared with other work
the ratio is what to read, not the seconds.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PRESETS = "cover,overlap,weight,full"


QUICK = [
    "augment=none",
    "optimizer.T_min=0.1",
    "optimizer.alpha=0.5",
    "optimizer.steps_per_temp=100",
    "artifacts.overlays=2",
]


def sweep(cwd: Path, data: Path, workers: int, folds: int, work: str) -> float:
    args = [
        sys.executable,
        "-m",
        "furniseg",
        "-m",
        f"+energy={PRESETS}",
        "data=coco",
        f"data.root={data}",
        f"protocol.folds={folds}",
        *(QUICK if work == "quick" else []),
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={workers}",
    ]
    env = {
        **os.environ,
        "MLFLOW_DISABLE_TELEMETRY": "true",
        "DO_NOT_TRACK": "true",
        "PYTHONWARNINGS": "ignore",
    }
    env.pop("MLFLOW_TRACKING_URI", None)
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"sweep with {workers} worker(s) failed:\n{proc.stderr[-2000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8, help="images in the dataset")
    ap.add_argument("--folds", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="sweeps per setting (the best counts)")
    ap.add_argument("--work", choices=("quick", "default"), default="quick")
    a = ap.parse_args()
    from furniseg.data.cache import generate_to
    from furniseg.data.params import GeneratorParams

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        data = generate_to(root / "data", GeneratorParams(n=a.n, seed=0), progress=False)
        times: dict[int, list[float]] = {1: [], 2: []}
        for r in range(a.repeat):
            for workers in (1, 2):
                cwd = root / f"w{workers}_{r}"
                cwd.mkdir()
                times[workers].append(sweep(cwd, data, workers, a.folds, a.work))
    best = {w: min(t) for w, t in times.items()}
    print(
        f"4-job sweep, joblib launcher, {a.n} images, {a.folds} folds, work={a.work}, fresh store, "
        f"{os.cpu_count()} cores, best of {a.repeat}"
    )
    print(f"{'workers':>8} {'wall s':>8}")
    for w, t in best.items():
        print(f"{w:>8} {t:8.1f}")
    print(f"speed-up 2 vs 1 workers: {best[1] / best[2]:.2f}x")


if __name__ == "__main__":
    main()
