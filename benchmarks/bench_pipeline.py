"""Selection on REAL pools: the energy ablation (paper Fig. 6) and held-out weight tuning.

    python benchmarks/bench_pipeline.py [--n 40] [--folds 2] [--depth on] [--cache PATH]
                                        [--tune] [--seeds 1] [--tune-seeds 3]

The real pipeline (``compose(["+energy=full", "depth=on"])``, the config's default stages)
is fit per fold (cross-validation over the built-in synthetic set, folds fixed by seed 0 as
the experiment runner makes them) and run once per test image up to the weighted pool; the
pools are pickled to ``--cache`` (reused when present, so only the selection is re-run).
Then only the selection (``optimizer=rjmcmc``, its default schedule) runs per energy preset
in ``conf/energy/`` and prints, in the front frame against ``front.gt_boxes``:
structure P/R/F1, label accuracies, ``segmentation/combined``, mean K predicted vs true and
selection seconds per image. "achievable" is an oracle that keeps, for each true element,
the best-matching proposal (one-to-one, IoU > 0.65) with its true label: the F1 ceiling the
pool allows. ``--tune`` evaluates a few candidate changes to ``full`` on one half of the
cached images (even positions, ``--tune-seeds`` chains each), picks the best structure F1
and reports it, the release setting and the configured ``full`` on the other half.
(The objectness stage's own figures: ``benchmarks/bench_objectness.py``.)
"""

from __future__ import annotations

import argparse
import copy
import os
import pickle
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from furniseg.core import evaluation as ev
from furniseg.core.config import compose, group_options
from furniseg.core.experiment import cv_folds
from furniseg.core.pipeline import Pipeline, build_components, image_seed
from furniseg.core.registry import DATASETS, ENERGY_TERMS, MOVES, OPTIMIZERS
from furniseg.core.types import N_LABELS


def build_cache(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Everything up to the weighted pool, once per test image (the expensive part)."""
    path = Path(args.cache)
    if path.exists():
        with path.open("rb") as f:
            return pickle.load(f)
    cfg = compose(["+energy=full", f"depth={args.depth}"])
    t0 = time.perf_counter()
    data = DATASETS.build(cfg["data"] | {"n": args.n}).load()
    print(f"{len(data)} images loaded in {time.perf_counter() - t0:.1f} s", flush=True)
    items = []
    for fold, (tr, te) in enumerate(cv_folds(len(data), args.folds, int(cfg.get("seed", 0)))):
        if fold >= args.fit_folds:
            break
        pipe = Pipeline(cfg)
        t0 = time.perf_counter()
        pipe.fit([data[i] for i in tr])
        print(f"fold {fold}: fit on {len(tr)} in {time.perf_counter() - t0:.0f} s", flush=True)
        for i in te:
            s = data[i]
            front = pipe.front(s)
            edges, boxes = pipe.proposals(front)
            weighted = pipe.weigh(front, edges, boxes)
            items.append({"id": int(s.id), "weighted": weighted, "gt_boxes": front.gt_boxes,
                          "gt_labels": front.gt_labels})  # fmt: skip
        print(f"fold {fold}: {len(te)} pools in {time.perf_counter() - t0:.0f} s", flush=True)
    with path.open("wb") as f:
        pickle.dump(items, f)
    return items


def achievable(items: list[dict[str, Any]], true_labels: bool = True) -> ev.Counts:
    """Oracle: best one-to-one proposal per true element, with the true label (or the
    weighting's argmax label: the label accuracy the weights allow on those rectangles)."""
    acc = ev.Counts()
    for it in items:
        w = it["weighted"]
        pi, gi = ev.match(w.boxes, it["gt_boxes"])
        labels = it["gt_labels"][gi] if true_labels else w.probs[pi].argmax(axis=1)
        acc += ev.evaluate_image(w.boxes[pi], labels, it["gt_boxes"], it["gt_labels"])
    return acc


def run_selection(items: list[dict[str, Any]], energy: dict[str, Any], opt_cfg: dict[str, Any],
                  moves: list[Any], seeds: int) -> dict[str, float]:  # fmt: skip
    terms = build_components(energy["terms"], ENERGY_TERMS, "energy.terms", use_depth=True)
    opt = OPTIMIZERS.build(opt_cfg, where="optimizer")
    acc = ev.Counts()
    secs, k_pred, k_true = [], [], []
    for seed in range(seeds):
        for it in items:
            w = it["weighted"]
            t0 = time.perf_counter()
            sel = opt.select(w, terms, moves, image_seed(seed, it["id"]))
            secs.append(time.perf_counter() - t0)
            rect = sel.entries // N_LABELS
            acc += ev.evaluate_image(w.boxes[rect].reshape(-1, 4), sel.entries % N_LABELS,
                                     it["gt_boxes"], it["gt_labels"])  # fmt: skip
            k_pred.append(len(rect))
            k_true.append(len(it["gt_boxes"]))
    m = ev.metrics(acc)
    m["k_pred"] = float(np.mean(k_pred))
    m["k_true"] = float(np.mean(k_true))
    m["sel_s"] = statistics.median(secs)
    return m


HEAD = (f"{'setting':<34} {'F1':>5} {'P':>5} {'R':>5} {'acc':>5} {'door':>5} {'drawr':>5} "
        f"{'shelf':>5} {'comb':>5} {'K/Ktrue':>9} {'sel s':>6}")  # fmt: skip


def row(name: str, m: dict[str, float]) -> str:
    def g(k: str) -> str:
        return f"{m[k]:5.3f}" if k in m else "  -  "

    kk = f"{m['k_pred']:.1f}/{m['k_true']:.1f}" if "k_pred" in m else "-"
    return (f"{name:<34} {g('structure/f1')} {g('structure/precision')} "
            f"{g('structure/recall')} {g('label/acc_mean')} {g('label/acc_door')} "
            f"{g('label/acc_drawer')} {g('label/acc_shelf')} {g('segmentation/combined')} "
            f"{kk:>9} {m['sel_s'] if 'sel_s' in m else float('nan'):6.3f}")  # fmt: skip


def with_params(energy: dict[str, Any], **changes: dict[str, Any]) -> dict[str, Any]:
    e = copy.deepcopy(energy)
    for term, params in changes.items():
        e["terms"][term].update(params)
    return e


def candidates(full: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Principled variants of ``full``: the form of E_w (Eq. 8) -- the paper's mean, or the
    sum with its per-element price ``offset`` -- and how much one more element costs (the
    state size term, Eq. 11: ``divisor`` 10 is the release's -K/10, a negative divisor D a
    small cost +K/|D| per element)."""
    out = {"paper (mean E_w, -K/10)": with_params(
        full, weight={"form": "mean"}, state_size={"divisor": 10.0})}  # fmt: skip
    out["mean E_w"] = with_params(full, weight={"form": "mean"})
    for off in (0.4, 0.5, 0.6, 0.7):
        out[f"summed E_w, offset {off}"] = with_params(full, weight={"form": "sum", "offset": off})
    for d in (10.0, -50.0):
        out[f"summed 0.6, divisor {d}"] = with_params(
            full, weight={"form": "sum", "offset": 0.6}, state_size={"divisor": d}
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--folds", type=int, default=2)
    ap.add_argument("--fit-folds", type=int, default=2, help="folds actually run (<= folds)")
    ap.add_argument("--depth", default="on", choices=["on", "off"])
    ap.add_argument("--cache", default="/tmp/furniseg_bench_pipeline_pools.pkl")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--tune", action="store_true")
    ap.add_argument("--tune-seeds", type=int, default=3)
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

    items = build_cache(args)
    cfg = compose(["+energy=full", f"depth={args.depth}"])
    moves = build_components(cfg["moves"]["kernels"], MOVES, "moves.kernels")
    opt_cfg = cfg["optimizer"]
    n_props = np.mean([len(it["weighted"]) for it in items])
    print(f"{len(items)} cached pools (mean {n_props:.0f} proposals), optimizer "
          f"T0={opt_cfg['T0']} T_min={opt_cfg['T_min']} alpha={opt_cfg['alpha']} "
          f"steps={opt_cfg['steps_per_temp']}, seeds={args.seeds}")  # fmt: skip
    print(HEAD)
    print(row("achievable (oracle selection)", ev.metrics(achievable(items))))
    print(row("  same, weighting's argmax labels", ev.metrics(achievable(items, False))))
    for preset in group_options("energy"):
        energy = compose([f"+energy={preset}", f"depth={args.depth}"])["energy"]
        print(row(preset, run_selection(items, energy, opt_cfg, moves, args.seeds)), flush=True)
    if not args.tune:
        return
    full = compose(["+energy=full", f"depth={args.depth}"])["energy"]
    half_a, half_b = items[0::2], items[1::2]
    print(f"\ntuning on half A ({len(half_a)} images), reported on half B ({len(half_b)})")
    print(HEAD)
    scores = {}
    cands = candidates(full)
    for name, energy in cands.items():
        m = run_selection(half_a, energy, opt_cfg, moves, args.tune_seeds)
        scores[name] = m["structure/f1"]
        print(row("A: " + name, m), flush=True)
    best = max(scores, key=scores.get)
    print(f"chosen on A by structure F1: {best}")
    paper = "paper (mean E_w, -K/10)"
    for name, energy in ((paper, cands[paper]), ("full (as configured)", full),
                         (best, cands[best])):  # fmt: skip
        print(row("B: " + name, run_selection(half_b, energy, opt_cfg, moves, args.tune_seeds)))


if __name__ == "__main__":
    main()
