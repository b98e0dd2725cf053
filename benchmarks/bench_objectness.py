"""The objectness stage on real pools: how well it tells elements from confusions, and
what that is worth to selection.

    python benchmarks/bench_objectness.py [--n 160] [--folds 4] [--depth on]
                                          [--cache PATH] [--edge-cache PATH]
                                          [--fit-images N] [--perturb]
                                          [--variants "gradients + valleys;+ pool context, 2 rounds"]
                                          [--save PATH]

Pools come from ``bench_pipeline.py``'s cache (built there if missing: the real pipeline fit
per fold, every test image run up to the weighted pool). Each proposal is labelled an
element when its IoU with a true one exceeds 0.65. For each feature variant the
objectness classifier (``objectness=learned``'s) is trained across folds -- on
``--fit-images`` pools of the other folds' images, as ``fit`` would on its training
images -- and scores the held-out fold's pools; variants with ``edge_cues`` (the default)
read each image's edge layers from the configured edge stage fitted on the other folds'
images (``--edge-cache``, built if missing: about 30 s per fold). Printed: ROC AUC over
all proposals and against each kind of confusion (fragment: > 80% inside one true element;
merge: holds two or more; shifted; other), then structure/label figures of the selection with the paper's
mean E_w (``+energy=paper``'s form, with full's state size) and with ``full``'s summed E_w,
and with an oracle objectness (1 for elements, 0 otherwise) as the ceiling. ``--perturb``
also scores the same boxes on the test fronts after blur, noise and halved contrast (and,
with depth, extra depth noise and dropouts) the classifier never saw in training.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from pathlib import Path

import numpy as np
from sklearn.metrics import roc_auc_score

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pipeline import HEAD, build_cache, row, run_selection, with_params  # noqa: E402

from furniseg.app.config import compose  # noqa: E402
from furniseg.app.experiment import cv_folds  # noqa: E402
from furniseg.core.geometry import box_area, box_intersection  # noqa: E402
from furniseg.core.pipeline import Pipeline, build_components  # noqa: E402
from furniseg.core.registry import DATA, MOVES, OBJECTNESS  # noqa: E402
from furniseg.core.types import EdgeMap  # noqa: E402


def perturb(front, seed: int):  # noqa: ANN001, ANN201
    """Blur, noise and halved contrast (as bench_proposals.py), plus 4 mm depth noise and
    10 % dropouts when there is depth."""
    import cv2

    from furniseg.core.types import Front

    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(front.rgb.astype(np.float32), (0, 0), 1.2)
    img = (img - img.mean()) * 0.5 + img.mean() + rng.normal(0, 6, img.shape)
    depth = front.depth
    if depth is not None:
        depth = depth + rng.normal(0, 0.004, depth.shape).astype(np.float32)
        depth[rng.random(depth.shape) < 0.1] = 0.0
    rgb = np.clip(img, 0, 255).astype(np.uint8)
    return Front(front.sample_id, rgb, depth, front.H, front.gt_boxes, front.gt_labels)


VARIANTS = {
    "gradients only": {"valleys": False, "context": False},
    "gradients + valleys": {"valleys": True, "context": False},
    "+ pool context (default)": {"valleys": True, "context": True},
    "+ pool context, 40k rows": {"valleys": True, "context": True, "max_rows": 40000},
    # the ensemble's budget: half the trees at twice the step, on the same or twice the rows
    "+ pool context, 150 trees, lr 0.2": {"iterations": 150, "learning_rate": 0.2},
    "+ pool context, 150 trees, lr 0.2, 80k rows": {
        "iterations": 150,
        "learning_rate": 0.2,
        "max_rows": 80000,
    },
    # regularisation: 1,000 correlated proposals per image, so a leaf of 20 rows may be one
    # image's quirk
    "+ pool context, min leaf 200": {"min_leaf": 200},
    "+ pool context, l2 1": {"l2": 1.0},
    "+ pool context, 31 leaves": {"leaves": 31},
    # a third stage re-reads the pool's relations from the second stage's scores
    "+ pool context, 2 rounds": {"rounds": 2},
    # signed depth steps at the sides: a shelf is a recess on all four
    "+ pool context, depth steps": {"steps": True},
    # where the handles sit inside the box (unlearned detectors of the weighting)
    "+ pool context, handles": {"handles": True},
    "+ pool context, handles, depth steps": {"handles": True, "steps": True},
    # photometric copies of the training fronts: more varied rows for the same pools
    "+ pool context, 1 copy": {"copies": 1},
    "+ pool context, depth steps, 1 copy": {"steps": True, "copies": 1},
    "+ pool context, handles, 1 copy": {"handles": True, "copies": 1},
    "+ pool context, handles, 60k rows": {"handles": True, "max_rows": 60000},
    # more of the ~120,000 pool rows (the fits are a third cheaper, binned.py)
    "+ pool context, 60k rows": {"max_rows": 60000},
    "+ pool context, 80k rows": {"max_rows": 80000},
    "+ pool context, 1 copy, 80k rows": {"copies": 1, "max_rows": 80000},
    "+ pool context, 500 trees": {"iterations": 500},
    "+ pool context, 600 trees, lr 0.05": {"iterations": 600, "learning_rate": 0.05},
    # cues read from the learned edge map (held-out: the fold's edge stage never saw the
    # image); a default, so "(default)" above has them
    "+ pool context, no edge cues": {"edge_cues": False},
    "+ pool context, edge cues": {"edge_cues": True},
    # with depth: how far behind its nearest surroundings the rest of them lie (a box cut
    # inside an open shelf has the same cavity beyond one side); a default
    "+ pool context, no recess": {"recess": False},
    "+ pool context, recess": {"recess": True},
    # how large a box is (relative to the front) left out of the shape cues
    "+ pool context, scale-free shape": {"shape": "scale_free"},
    "+ pool context, no shape": {"shape": "none"},
}


def held_out_edges(args: argparse.Namespace, cfg: dict, data: list, fronts: dict) -> dict:
    """Per image, the layers of its edge map from an edge stage fitted on the other folds
    (what a test image gets), cached in ``--edge-cache``: the edge cues' input."""
    import pickle

    from furniseg.core.registry import EDGES

    path = Path(args.edge_cache)
    if path.exists():
        with path.open("rb") as f:
            return pickle.load(f)
    maps: dict[int, dict[str, np.ndarray]] = {}
    for tr, te in cv_folds(len(data), args.folds, int(cfg.get("seed", 0))):
        t0 = time.perf_counter()
        edges = EDGES.build(cfg["edges"], where="edges", use_depth=args.depth == "on",
                            n_jobs=int(cfg.get("n_jobs", 1)))  # fmt: skip
        edges.fit([fronts[int(data[i].id)] for i in tr])
        for i in te:
            sid = int(data[i].id)
            e = edges.detect(fronts[sid])
            maps[sid] = {k: v.astype(np.float16) for k, v in e.layers.items()
                         if k in ("rgb", "depth")} | {"strength": e.strength.astype(np.float16)}  # fmt: skip
        print(f"held-out edge maps of {len(te)} images in {time.perf_counter() - t0:.0f} s",
              flush=True)  # fmt: skip
    with path.open("wb") as f:
        pickle.dump(maps, f)
    return maps


def edge_map(layers: dict[str, np.ndarray]) -> EdgeMap:
    """An EdgeMap of cached layers, for ``edge_cues`` (which reads only the probability
    layers; the binary map is the strength thresholded at 0.5, a stand-in)."""
    strength = layers["strength"].astype(np.float32)
    return EdgeMap(strength, strength > 0.5,
                   {k: v.astype(np.float32) for k, v in layers.items() if k != "strength"})  # fmt: skip


def overlap_kinds(boxes: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per proposal: 0 element (IoU > 0.65), 1 fragment, 2 merge, 3 shifted, 4 other."""
    inter = box_intersection(boxes, gt)
    area_a, area_g = box_area(boxes), box_area(gt)
    iou = inter / (area_a[:, None] + area_g[None] - inter)
    inside, holds = inter / area_a[:, None], inter / area_g[None]
    kind = np.full(len(boxes), 4)
    kind[iou.max(1) > 0.4] = 3
    kind[inside.max(1) > 0.8] = 1
    kind[(holds > 0.8).sum(1) >= 2] = 2
    kind[iou.max(1) > 0.65] = 0
    return kind


def _with_objectness(item: dict, scores: np.ndarray) -> dict:
    w = copy.copy(item["weighted"])
    w.objectness = scores
    return item | {"weighted": w}


def parse_variants(spec: str) -> list[str]:
    """``--variants`` -> the names or beginnings asked for: split at ';' when there is one;
    else the whole string when it is a variant's name or begins one (names hold commas:
    "+ pool context, 1 copy" is one variant, not three beginnings), else split at ','."""
    spec = spec.strip()
    if ";" in spec:
        parts = spec.split(";")
    elif not spec or any(k.startswith(spec) for k in VARIANTS):
        parts = [spec]
    else:
        parts = spec.split(",")
    return [w.strip() for w in parts if w.strip()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=160)
    ap.add_argument("--folds", type=int, default=4)
    ap.add_argument("--depth", default="on", choices=["on", "off"])
    ap.add_argument("--cache", default="")
    ap.add_argument("--fit-images", type=int, default=None, help="default: the config's")
    ap.add_argument("--perturb", action="store_true")
    ap.add_argument("--variants", default="", help="variant names (exact: that one) or their beginnings, "
                    "separated by ';' (by ',' when the string is no name nor a name's beginning); default all")  # fmt: skip
    ap.add_argument("--edge-cache", default="", help="held-out edge maps (built if missing; "
                    "default: next to --cache)")  # fmt: skip
    ap.add_argument("--save", default="", help="pickle the pools with the first variant's "
                    "cross-fold objectness here (a bench_pipeline.py --cache)")  # fmt: skip
    args = ap.parse_args()
    wanted = parse_variants(args.variants)
    # a full name picks that variant alone, a beginning every variant it begins
    picked = [k for k in VARIANTS if not wanted or k in wanted]
    picked += [k for k in VARIANTS if k not in picked
               and any(w not in VARIANTS and k.startswith(w) for w in wanted)]  # fmt: skip
    variants = {k: VARIANTS[k] for k in VARIANTS if k in picked}
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    args.fit_folds = args.folds
    args.pool_set = []  # build_cache's pool overrides: the default pools here
    args.cache = args.cache or f"/tmp/furniseg_bench_pools_n{args.n}_{args.depth}.pkl"
    items = {int(it["id"]): it for it in build_cache(args)}
    cfg = compose(["+energy=full", f"depth={args.depth}"])
    data = DATA.build(cfg["data"] | {"n": args.n}).load()
    pipe = Pipeline(cfg)
    fronts = {int(s.id): pipe.front(s) for s in data if int(s.id) in items}
    args.edge_cache = args.edge_cache or f"{args.cache}.edges{args.folds}.pkl"
    uses_edges = any((cfg["objectness"] | p).get("edge_cues") for p in variants.values())
    emaps = held_out_edges(args, cfg, data, fronts) if uses_edges else {}

    def edge_of(front):  # noqa: ANN001, ANN202
        layers = emaps.get(int(front.sample_id))
        return edge_map(layers) if layers is not None else None

    kinds = {i: overlap_kinds(it["weighted"].boxes, it["gt_boxes"]) for i, it in items.items()}
    moves = build_components(cfg["moves"]["kernels"], MOVES, "moves.kernels")
    full = cfg["energy"]
    energies = {
        "mean E_w": with_params(full, weight={"form": "mean"}),
        "summed E_w (full)": full,
    }
    results = []
    for name, params in variants.items():
        t0 = time.perf_counter()
        scored, bent = {}, {}
        for tr, te in cv_folds(len(data), args.folds, int(cfg.get("seed", 0))):
            model = OBJECTNESS.build(
                cfg["objectness"]
                | params
                | ({"fit_images": args.fit_images} if args.fit_images else {}),
                use_depth=args.depth == "on",
            )
            train = [fronts[int(data[i].id)] for i in tr]
            model.fit_pools(
                train, lambda f: (edge_of(f), items[int(f.sample_id)]["weighted"].boxes)
            )
            for i in te:
                sid = int(data[i].id)
                scored[sid] = model.score(
                    fronts[sid], edge_of(fronts[sid]), items[sid]["weighted"].boxes
                )
                if args.perturb:  # (edge cues: the clean image's edge map)
                    bent[sid] = model.score(
                        perturb(fronts[sid], sid),
                        edge_of(fronts[sid]),
                        items[sid]["weighted"].boxes,
                    )
        secs = time.perf_counter() - t0
        s = np.concatenate([scored[i] for i in items])
        k = np.concatenate([kinds[i] for i in items])
        aucs = [roc_auc_score(k == 0, s)]
        for kind in (1, 2, 3, 4):
            sel = (k == 0) | (k == kind)
            aucs.append(roc_auc_score(k[sel] == 0, s[sel]))
        results.append((name, aucs, scored, secs))
        if args.perturb:
            aucs_p = [roc_auc_score(k == 0, np.concatenate([bent[i] for i in items]))]
            results.append((f"{name}, perturbed", aucs_p, bent, secs))
    oracle = {i: (kinds[i] == 0).astype(float) for i in items}
    if args.save:
        import pickle

        scored = results[0][2]
        with open(args.save, "wb") as f:
            pickle.dump([_with_objectness(it, scored[i]) for i, it in items.items()], f)
    print(f"{len(items)} pools, {np.mean([len(it['weighted']) for it in items.values()]):.0f} "
          f"proposals each, share of elements {np.mean(np.concatenate(list(kinds.values())) == 0):.3f}")  # fmt: skip
    print(f"\n{'objectness features':<34} {'AUC':>6} {'frag':>6} {'merge':>6} {'shift':>6} "
          f"{'other':>6} {'fit+score s':>11}")  # fmt: skip
    for name, aucs, _, secs in results:
        print(f"{name:<34} " + " ".join(f"{a:6.3f}" for a in aucs) + f" {secs:11.0f}")
    print("\n" + HEAD)
    for name, scores in [(r[0], r[2]) for r in results] + [("oracle objectness", oracle)]:
        pools = [_with_objectness(it, scores[i]) for i, it in items.items()]
        for ename, energy in energies.items():
            m = run_selection(pools, energy, cfg["optimizer"], moves, 1)
            print(row(f"{name[:22]}, {ename}", m), flush=True)


if __name__ == "__main__":
    main()
