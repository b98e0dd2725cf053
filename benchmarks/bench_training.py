"""Where one fold's training time goes, and how much of the machine it leaves idle.

    python benchmarks/bench_training.py [--depth on] [--fold 0] [--set KEY=VALUE ...]

Fits the real pipeline (``compose(["+energy=full", "depth=on", *--set])``) on the training
fronts of one fold of the configured dataset (``protocol``'s split, as the main job)
and prints each phase's wall time with the share of the machine's CPU time that was idle
meanwhile (``/proc/stat``, sampled every 0.25 s; Linux only). The phases are the pipeline's
stages (``fit:<stage>``) and, inside the objectness's fit, the held-out half edge stages,
the training pools (one ``map_pools`` per half) and the stacked boosted fits
(``fit_stacked``, of which ``halves_parallel`` is the first-stage fits side by side, and
``boosted fit (main process)`` the last stage's). With ``edges.merge_held_out`` the held-out
edge stages are fitted inside ``fit:edges``, which is made of them. Below the phases, the
total wall time and call count of each label (``edge forest trees``: every random forest
grown; ``boosted predict``, ``context_cues``: the stack's scoring between its stages). An
idle share well above 0 on a quiet machine is a core the phase does not use.

The timers wrap the phases' methods in this process only; the fitted pipeline is the one
the main job would fit.
"""

from __future__ import annotations

import argparse
import functools
import threading
import time
from collections.abc import Callable
from itertools import islice
from typing import Any

import numpy as np
from sklearn.ensemble import RandomForestClassifier

import furniseg.core.pipeline as pipeline_mod
import furniseg.plugins.objectness.learned as learned_mod
from furniseg.app.config import compose
from furniseg.app.experiment import splits

Mark = tuple[str, float, float]


def cpu_counters() -> tuple[int, int]:
    """(all jiffies, idle + iowait jiffies) of the whole machine."""
    with open("/proc/stat") as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    return sum(v), v[3] + v[4]


class Sampler(threading.Thread):
    def __init__(self, every: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.every, self.stopped, self.rows = every, threading.Event(), []

    def run(self) -> None:
        while not self.stopped.is_set():
            self.rows.append((time.perf_counter(), *cpu_counters()))
            time.sleep(self.every)

    def idle_share(self, a: float, b: float) -> float:
        t = np.array([r[0] for r in self.rows])
        i, j = int(np.searchsorted(t, a)), int(np.searchsorted(t, b)) - 1
        if j <= i:
            return float("nan")
        (_, ta, ia), (_, tb, ib) = self.rows[i], self.rows[j]
        return (ib - ia) / max(tb - ta, 1)


def timed(owner: Any, name: str, label: str, marks: list[Mark]) -> None:
    """Replace ``owner.name`` by a wrapper that appends (label, start, end) to ``marks``."""
    inner: Callable[..., Any] = getattr(owner, name)

    @functools.wraps(inner)  # pickled by name: a worker process calls the unwrapped one
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            marks.append((label, t0, time.perf_counter()))

    setattr(owner, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depth", default="on", choices=["on", "off"])
    ap.add_argument("--fold", type=int, default=0)
    ap.add_argument("--set", nargs="*", default=[], help="config overrides, KEY=VALUE")
    args = ap.parse_args()
    cfg = compose(["+energy=full", f"depth={args.depth}", *args.set])
    train, _ = next(islice(splits(cfg), args.fold, None))  # the main job's fold
    marks: list[Mark] = []
    pipe = pipeline_mod.Pipeline(cfg)
    for key, plugin in pipe.plugins.items():
        if hasattr(plugin, "fit"):
            timed(plugin, "fit", f"fit:{key}", marks)
    timed(pipeline_mod._Propose, "edge_halves", "held-out edge stages", marks)
    timed(pipeline_mod.Pipeline, "map_pools", "map_pools", marks)
    timed(learned_mod.LearnedObjectness, "_fit_stacked", "fit_stacked", marks)
    timed(learned_mod.LearnedObjectness, "_fit", "boosted fit (main process)", marks)
    timed(learned_mod, "context_cues", "context_cues", marks)
    timed(learned_mod, "_proba", "boosted predict", marks)
    timed(RandomForestClassifier, "fit", "edge forest trees", marks)

    class TimedParallel(learned_mod.Parallel):  # the stack's two half fits side by side
        def __call__(self, iterable: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return super().__call__(iterable)
            finally:
                marks.append(("halves_parallel", t0, time.perf_counter()))

    learned_mod.Parallel = TimedParallel
    sampler = Sampler()
    sampler.start()
    t0 = time.perf_counter()
    fronts = [pipe.front(s) for s in train]
    pipe.fit_fronts(fronts)
    marks.append(("whole fit", t0, time.perf_counter()))
    sampler.stopped.set()
    sampler.join()
    print(f"fold {args.fold}: {len(fronts)} training fronts, depth {args.depth}")
    print(f"{'phase':<24} {'start s':>8} {'wall s':>8} {'idle':>6}")
    for label, a, b in sorted(marks, key=lambda m: (m[1], -m[2])):
        if b - a < 0.05:
            continue
        idle = sampler.idle_share(a, b)
        print(f"{label:<24} {a - t0:8.1f} {b - a:8.1f} {idle:6.2f}")
    totals: dict[str, list[float]] = {}
    for label, a, b in marks:
        totals.setdefault(label, []).append(b - a)
    print(f"\n{'totals':<28} {'calls':>6} {'wall s':>8}")
    for label, t in sorted(totals.items(), key=lambda kv: -sum(kv[1])):
        print(f"{label:<28} {len(t):6d} {sum(t):8.1f}")


if __name__ == "__main__":
    main()
