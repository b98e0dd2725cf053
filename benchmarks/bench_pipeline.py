"""Selection on REAL pools: the energy ablation (paper Fig. 6) and held-out weight tuning.

    python benchmarks/bench_pipeline.py [--n 40] [--folds 2] [--depth on] [--cache PATH]
                                        [--tune] [--seeds 1] [--tune-seeds 3]
                                        [--presets full,cover] [--set KEY=VALUE ...]
                                        [--pool-set KEY=VALUE ...]

The real pipeline (``compose(["+energy=full", "depth=on"])``, the config's default stages)
is fit per fold (cross-validation over the built-in synthetic set, folds fixed by seed 0 as
the experiment runner makes them) and run once per test image up to the weighted pool; the
pools are pickled to ``--cache`` (reused when present, so only the selection is re-run);
``--pool-set`` overrides the config the pools are built with (e.g. proposer settings; the
cache remembers them and refuses to be reused with others).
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

from furniseg.app.config import compose, group_options
from furniseg.app.experiment import cv_folds
from furniseg.core import evaluation as ev
from furniseg.core.energy import EnergyContext, State, entry_weights, total_energy
from furniseg.core.geometry import box_area, box_intersection, box_iou
from furniseg.core.pipeline import Pipeline, build_components, image_seed
from furniseg.core.registry import DATA, ENERGY, MOVES, OPTIMIZER
from furniseg.core.types import N_LABELS


def build_cache(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Everything up to the weighted pool, once per test image (the expensive part)."""
    path = Path(args.cache)
    if path.exists():
        with path.open("rb") as f:
            items = pickle.load(f)
        # caches of --pool-set runs say how they were built; older ones are plain lists
        built = items.get("pool_set", []) if isinstance(items, dict) else []
        if built != args.pool_set:
            raise SystemExit(f"{path}: built with --pool-set {built}, not {args.pool_set}")
        return items["items"] if isinstance(items, dict) else items
    cfg = compose(["+energy=full", f"depth={args.depth}", *args.pool_set])
    t0 = time.perf_counter()
    data = DATA.build(cfg["data"] | {"n": args.n}).load()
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
        pickle.dump({"pool_set": args.pool_set, "items": items} if args.pool_set else items, f)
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
                  moves: list[Any], seeds: int, argmax: dict[str, float] | None = None,
                  ) -> dict[str, float]:  # fmt: skip
    """Selection per image; with ``argmax`` (a dict filled in place) also the metrics of the
    same selected rectangles relabelled by the weighting's argmax label -- what the joint
    label inference (label terms, exchange moves) gains or loses over p(l | r) alone."""
    terms = build_components(energy["terms"], ENERGY, "energy.terms", use_depth=True)
    opt = OPTIMIZER.build(opt_cfg, where="optimizer")
    acc, acc_argmax = ev.Counts(), ev.Counts()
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
            if argmax is not None:
                acc_argmax += ev.evaluate_image(w.boxes[rect].reshape(-1, 4),
                                                w.probs[rect].reshape(-1, N_LABELS).argmax(1),
                                                it["gt_boxes"], it["gt_labels"])  # fmt: skip
            k_pred.append(len(rect))
            k_true.append(len(it["gt_boxes"]))
    m = ev.metrics(acc)
    m["k_pred"] = float(np.mean(k_pred))
    m["k_true"] = float(np.mean(k_true))
    m["sel_s"] = statistics.median(secs)
    if argmax is not None:
        argmax.update(ev.metrics(acc_argmax) | {k: m[k] for k in ("k_pred", "k_true", "sel_s")})
    return m


def oracle_entries(w: Any, gt_boxes: np.ndarray) -> list[int]:
    """The achievable oracle's rectangles as a state (best one-to-one proposal per true
    element), each with the weighting's argmax label: the structure question only."""
    pi, _ = ev.match(w.boxes, gt_boxes)
    return [int(p) * N_LABELS + int(w.probs[p].argmax()) for p in pi]


def error_kinds(
    boxes: np.ndarray, gt: np.ndarray
) -> tuple[dict[str, int], dict[str, int], list[tuple[str, int, list[int]]], list[tuple[str, int]]]:
    """Unmatched selected boxes (false positives) and missed true elements (false negatives)
    by kind. A false positive is a *merge* when it holds most of two or more true elements,
    a *fragment* when it lies (80 %) inside one, *shifted* at IoU 0.3-0.65 with one, a
    *duplicate* when IoU > 0.65 with an element matched to another box, else *other*. A miss
    is *merged* / *fragmented* when a selected merge / fragments cover it, *shifted* when a
    selected box overlaps it at IoU 0.3-0.65, else *uncovered*. Also, per false positive,
    (kind, box index, the true elements it cuts or merges), and per miss (kind, element)."""
    fp = dict.fromkeys(("merge", "fragment", "shifted", "duplicate", "other"), 0)
    fn = dict.fromkeys(("merged", "fragmented", "shifted", "uncovered"), 0)
    missed: list[tuple[str, int]] = []
    pi, gi = ev.match(boxes, gt)
    if not len(gt):
        fp["other"] += len(boxes)
        return fp, fn, [], missed
    iou = box_iou(boxes, gt)
    inter = box_intersection(boxes, gt)
    area_b, area_g = box_area(boxes), box_area(gt)
    holds = inter / area_g[None, :] > 0.5  # box holds most of the element
    inside = inter / np.maximum(area_b[:, None], 1e-9) > 0.8
    kind_of = {}
    which: list[tuple[str, int, list[int]]] = []
    for b in sorted(set(range(len(boxes))) - set(pi.tolist())):
        if holds[b].sum() >= 2:
            k = "merge"
            which.append((k, b, np.flatnonzero(holds[b]).tolist()))
        elif inside[b].any():
            k = "fragment"
            which.append((k, b, [int(np.argmax(inside[b]))]))
        elif (iou[b] > 0.65).any():
            k = "duplicate"
        elif (iou[b] > 0.3).any():
            k = "shifted"
        else:
            k = "other"
        fp[k] += 1
        kind_of[b] = k
    for g in sorted(set(range(len(gt))) - set(gi.tolist())):
        if any(k == "merge" and holds[b, g] for b, k in kind_of.items()):
            m = "merged"
        elif any(k == "fragment" and inside[b, g] for b, k in kind_of.items()):
            m = "fragmented"
        elif (iou[:, g] > 0.3).any():
            m = "shifted"
        else:
            m = "uncovered"
        fn[m] += 1
        missed.append((m, g))
    return fp, fn, which, missed


def error_report(items: list[dict[str, Any]], energy: dict[str, Any], opt_cfg: dict[str, Any],
                 moves: list[Any]) -> None:  # fmt: skip
    """Where selection loses: per image, is the achievable oracle's state lower in energy
    than the chain's answer (a search failure) or not (the energy prefers the error); and
    the kinds of false positives and misses."""
    terms = build_components(energy["terms"], ENERGY, "energy.terms", use_depth=True)
    opt = OPTIMIZER.build(opt_cfg, where="optimizer")
    fp_all: dict[str, int] = {}
    fn_all: dict[str, int] = {}
    wrong = search_fail = 0
    # weights (p(l|r) x objectness, best label) of each error box and of the best proposal
    # (one-to-one, IoU > 0.65) of the elements it cuts / merges (nan: none in the pool)
    err_w: dict[str, list[float]] = {"fragment": [], "merge": []}
    elem_w: dict[str, list[float]] = {"fragment": [], "merge": []}
    frag_labels = np.zeros(N_LABELS, dtype=np.int64)
    # per kind of miss: the highest weight among the element's proposals at IoU > 0.65
    # (nan: none in the pool)
    miss_w: dict[str, list[float]] = {}
    # merges whose parts are all in the pool: (objectness of the merge, mean of its parts'
    # best proposals) and each term's energy change when the parts replace the merge
    obj_pair: list[tuple[float, float]] = []
    split_terms: list[list[float]] = []
    for it in items:
        w = it["weighted"]
        obj = np.ones(len(w.boxes)) if w.objectness is None else np.asarray(w.objectness)
        sel = opt.select(w, terms, moves, image_seed(0, it["id"]))
        rect = sel.entries // N_LABELS
        boxes = w.boxes[rect].reshape(-1, 4)
        fp, fn, which, missed = error_kinds(boxes, it["gt_boxes"])
        label_weights = entry_weights(w)
        weights = label_weights.max(axis=1)
        pp, pg = ev.match(w.boxes, it["gt_boxes"])
        best = dict(zip(pg.tolist(), pp.tolist(), strict=True))
        for kind, b, elems in which:
            err_w[kind].append(float(weights[rect[b]]))
            elem_w[kind] += [float(weights[best[g]]) if g in best else np.nan for g in elems]
            if kind == "fragment":
                frag_labels[int(it["gt_labels"][elems[0]])] += 1
        hits = box_iou(w.boxes, it["gt_boxes"]) > 0.65
        for kind, g in missed:
            top = float(weights[hits[:, g]].max()) if hits[:, g].any() else np.nan
            miss_w.setdefault(kind, []).append(top)
        for d, acc in ((fp, fp_all), (fn, fn_all)):
            for k, v in d.items():
                acc[k] = acc.get(k, 0) + v
        if sum(fp.values()) + sum(fn.values()) == 0:
            continue
        wrong += 1
        ctx = EnergyContext.from_pool(w, max_elements=64)
        for kind, b, elems in which:  # a merge is an error: only images with one have them
            if kind == "merge" and all(g in best for g in elems):
                parts = [best[g] for g in elems]
                obj_pair.append((float(obj[rect[b]]), float(np.mean(obj[parts]))))
                split_terms.append(
                    merge_split_change(ctx, terms, sel.entries, b, parts, label_weights)
                )
        oracle = oracle_entries(w, it["gt_boxes"])
        if oracle and total_energy(ctx, State(ctx, oracle), terms) < sel.energy - 1e-9:
            search_fail += 1
    n_fp, n_fn = sum(fp_all.values()), sum(fn_all.values())
    print(f"\nerrors of 'full' on {len(items)} images: {wrong} images with an error; on "
          f"{search_fail} of them the oracle state has the LOWER energy (search failure), on "
          f"{wrong - search_fail} the energy prefers the chain's answer")  # fmt: skip
    print(f"false positives {n_fp}: " + ", ".join(f"{k} {v}" for k, v in fp_all.items()))
    print(f"misses {n_fn}: " + ", ".join(f"{k} {v}" for k, v in fn_all.items()))
    print("fragments inside doors / drawers / shelves: " + " / ".join(map(str, frag_labels)))
    # a miss the pool holds, weighted below what E_w charges per element, is the weighting's
    # and objectness's false negative, not the proposals' nor the search's
    offset = float(energy["terms"].get("weight", {}).get("offset", 0.5))
    held = []
    for kind, ws in miss_w.items():
        a = np.asarray(ws)
        n_in = int((~np.isnan(a)).sum())
        low = int((a[~np.isnan(a)] < offset).sum())
        med = f", median best weight {np.nanmedian(a):.2f}, {low} below {offset:g}" if n_in else ""
        held.append(f"{kind} {n_in} of {len(a)}{med}")
    print("misses the pool holds (a proposal at IoU > 0.65): " + "; ".join(held))
    if split_terms:
        o = np.asarray(obj_pair)
        d = np.asarray(split_terms)
        print(f"merges whose parts are all in the pool: {len(o)} of {fp_all['merge']}; objectness "
              f"median {np.median(o[:, 0]):.2f} (merge) against {np.median(o[:, 1]):.2f} (its parts' "
              f"best proposals); energy change if the parts replace the merge (> 0: the term "
              f"prefers the merge), median per term: "
              + ", ".join(f"{t.key} {v:+.3f}" for t, v in zip(terms, np.median(d, axis=0), strict=True))
              + f"; total {np.median(d.sum(axis=1)):+.3f}, lower for the parts in "
              f"{(d.sum(axis=1) < 0).mean():.0%}")  # fmt: skip
    for kind in ("fragment", "merge"):
        e = np.asarray(elem_w[kind])
        if not len(e):
            continue
        print(f"{kind}s: median weight {np.median(err_w[kind]):.2f}; their elements' best "
              f"proposal: none in the pool {np.isnan(e).mean():.0%}, else median weight "
              f"{np.nanmedian(e) if (~np.isnan(e)).any() else float('nan'):.2f}")  # fmt: skip


def merge_split_change(ctx: EnergyContext, terms: list[Any], entries: np.ndarray, b: int,
                       parts: list[int], weights: np.ndarray) -> list[float]:  # fmt: skip
    """Each term's energy change when the state's ``b``-th entry (a merge) is replaced by
    the rectangles ``parts`` (each with its best label; parts already in the state stay
    once)."""
    merge = int(entries[b])
    after = [int(e) for e in entries if int(e) != merge]
    have = {e // N_LABELS for e in after}
    after += [p * N_LABELS + int(weights[p].argmax()) for p in parts if p not in have]
    s0, s1 = State(ctx, [int(e) for e in entries]), State(ctx, after)
    return [t.weight * (t.total(ctx, s1) - t.total(ctx, s0)) for t in terms]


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
    ap.add_argument("--errors", action="store_true", help="where 'full' loses (kinds, energy)")
    ap.add_argument("--presets", default="", help="comma-separated energy presets (default all)")
    ap.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="config overrides for the selection (e.g. optimizer.steps_per_temp=3000)",
    )
    ap.add_argument(
        "--pool-set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="config overrides for building the pools (proposer, augment, objectness, ...); "
        "a new --cache path per setting",
    )
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

    items = build_cache(args)
    cfg = compose(["+energy=full", f"depth={args.depth}", *args.set])
    moves = build_components(cfg["moves"]["kernels"], MOVES, "moves.kernels")
    opt_cfg = cfg["optimizer"]
    n_props = np.mean([len(it["weighted"]) for it in items])
    print(f"{len(items)} cached pools (mean {n_props:.0f} proposals), optimizer "
          f"T0={opt_cfg['T0']} T_min={opt_cfg['T_min']} alpha={opt_cfg['alpha']} "
          f"steps={opt_cfg['steps_per_temp']}, seeds={args.seeds}")  # fmt: skip
    print(HEAD)
    print(row("achievable (oracle selection)", ev.metrics(achievable(items))))
    print(row("  same, weighting's argmax labels", ev.metrics(achievable(items, False))))
    presets = args.presets.split(",") if args.presets else group_options("energy")
    for preset in presets:
        energy = compose([f"+energy={preset}", f"depth={args.depth}", *args.set])["energy"]
        relabelled: dict[str, float] | None = {} if preset == "full" else None
        print(row(preset, run_selection(items, energy, opt_cfg, moves, args.seeds, relabelled)))
        if relabelled:
            print(row("  same boxes, argmax labels", relabelled), flush=True)
    if args.errors:
        full_e = compose(["+energy=full", f"depth={args.depth}", *args.set])["energy"]
        error_report(items, full_e, opt_cfg, moves)
    if not args.tune:
        return
    full = compose(["+energy=full", f"depth={args.depth}", *args.set])["energy"]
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
