"""Folds side by side against one fold at a time: the main job both ways, alternating.

    python benchmarks/bench_folds.py [--repeats 2] [--set KEY=VALUE ...]

Runs ``python -m furniseg +energy=full depth=on [--set ...]`` as a user would, in a scratch
folder per run (the built-in dataset is shared through ``runs/datasets`` of the current
folder, generated there before the first timed run), ``--repeats`` times each way, alternating
``protocol.parallel_folds=true`` and ``=false``, one run at a time. Prints each run's wall
time, CPU seconds (user + system of the run and its workers), wall per CPU second, and
whether its metrics equal the first run's (time and memory keys aside). This machine's
speed drifts between runs; the wall time per CPU second (how much of the cores a run keeps
busy) does not, so compare that column, and walls only of neighbouring rows.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one_run(parallel: bool, extra: list[str], datasets: Path) -> dict[str, float | bool | str]:
    with tempfile.TemporaryDirectory(prefix="bench_folds_") as tmp:
        cwd = Path(tmp)
        (cwd / "runs").mkdir()
        datasets.mkdir(parents=True, exist_ok=True)
        (cwd / "runs" / "datasets").symlink_to(datasets.resolve())
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        args = ["+energy=full", "depth=on", *extra, f"protocol.parallel_folds={parallel}"]
        env = dict(os.environ, MLFLOW_DISABLE_TELEMETRY="true")
        proc = subprocess.run(
            [sys.executable, "-m", "furniseg", *args],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            sys.exit(f"run failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        (out,) = (cwd / "runs" / "outputs").iterdir()
        metrics = json.loads((out / "metrics.json").read_text())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "parallel": parallel,
        "wall": wall,
        "cpu": cpu,
        "metrics": json.dumps(
            {
                k: v
                for k, v in metrics.items()
                if not k.startswith(("time/", "resources/", "sampler/proposals_per_s"))
            },
            sort_keys=True,
        ),
        "f1": metrics.get("structure/f1", float("nan")),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    datasets = Path.cwd() / "runs" / "datasets"
    # the dataset made (or found) here first, so that no timed run generates it
    from furniseg.app.config import compose
    from furniseg.core import registry as R

    cfg = R.to_plain(compose(["+energy=full", "depth=on", *args.set]))
    R.DATA.build(cfg["data"], where="data").load()
    rows = []
    print(
        f"{'parallel_folds':>14} {'wall s':>8} {'CPU s':>8} {'wall/CPU':>9} {'F1':>6}  same metrics"
    )
    for _ in range(args.repeats):
        for parallel in (True, False):
            r = one_run(parallel, args.set, datasets)
            rows.append(r)
            same = r["metrics"] == rows[0]["metrics"]
            print(
                f"{str(parallel):>14} {r['wall']:8.1f} {r['cpu']:8.1f} {r['wall'] / r['cpu']:9.3f} "
                f"{100 * r['f1']:6.1f}  {same}",
                flush=True,
            )
    on = [r["wall"] / r["cpu"] for r in rows if r["parallel"]]
    off = [r["wall"] / r["cpu"] for r in rows if not r["parallel"]]
    for parallel, ratios in ((True, on), (False, off)):
        print(
            f"parallel_folds={parallel}: mean wall per CPU second {sum(ratios) / len(ratios):.3f}"
        )
    print(f"side by side / one at a time: {sum(on) / sum(off):.3f} of the wall for the same work")


if __name__ == "__main__":
    main()
