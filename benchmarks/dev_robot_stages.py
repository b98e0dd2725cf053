"""Dev measurement of the learned robot-output stages (handles, articulation) on true boxes.

Generates train and test fronts (different generator seeds), fits ``handles=learned`` and
then ``articulation=learned`` on the handle stage's detections, and prints on the test
fronts' true boxes: handle precision / recall / F1 (IoU > 0.5, one-to-one per element),
"center hit" (share of true handles whose box holds a predicted handle's centre), hinge
accuracy on true doors, and the mean detect + infer time per front.

    python benchmarks/dev_robot_stages.py --n-train 80 --n-test 40 --seed 0 --test-seed 1
"""

from __future__ import annotations

import argparse
import ast
import pickle
import time
from pathlib import Path

import numpy as np

from furniseg.core.geometry import moved_boxes, rectify
from furniseg.core.registry import ARTICULATION, HANDLES
from furniseg.core.types import Front
from furniseg.data.generator import generate_sample
from furniseg.data.params import GeneratorParams


def make_fronts(seed: int, n: int, cache: str = "") -> list[Front]:
    """``n`` generated fronts of generator seed ``seed`` (depth kept; the stages are told
    whether to use it). With ``cache``, pickled there once and reread."""
    path = Path(cache) / f"fronts_{seed}_{n}.pkl" if cache else None
    if path is not None and path.exists():
        with path.open("rb") as fh:
            return pickle.load(fh)
    params = GeneratorParams(seed=seed, n=n)
    fronts = [rectify(generate_sample(params, i), 500, use_depth=True) for i in range(n)]
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            pickle.dump(fronts, fh)
    return fronts


def without_depth(front: Front) -> Front:
    from dataclasses import replace

    return replace(front, depth=None)


def jittered(front: Front, scale: float, seed: int) -> Front:
    """The front with its true boxes' sides moved by Laplace draws of ``scale`` times the
    box's width or height (clipped to 0.2): boxes like the selection's, the handles kept."""
    from dataclasses import replace

    shape = np.asarray(front.gt_boxes).reshape(-1, 4).shape
    move = np.clip(np.random.default_rng(seed).laplace(0.0, scale, shape), -0.2, 0.2)
    return replace(front, gt_boxes=moved_boxes(front.gt_boxes, move))


def match_handles(pred: np.ndarray, true: np.ndarray, thr: float = 0.5) -> tuple[int, int]:
    """(true positives, centre hits) of one element: greedy one-to-one IoU > thr matching,
    and the true handles whose box holds some predicted handle's centre."""
    from furniseg.core.geometry import box_iou

    pred = np.asarray(pred, dtype=np.float64).reshape(-1, 4)
    true = np.asarray(true, dtype=np.float64).reshape(-1, 4)
    if len(pred) == 0 or len(true) == 0:
        return 0, 0
    iou = box_iou(pred, true)
    tp = 0
    while iou.size and iou.max() > thr:
        i, j = np.unravel_index(int(iou.argmax()), iou.shape)
        tp += 1
        iou[i, :] = 0
        iou[:, j] = 0
    cx, cy = (pred[:, 0] + pred[:, 2]) / 2, (pred[:, 1] + pred[:, 3]) / 2
    inside = (
        (true[:, None, 0] <= cx[None])
        & (cx[None] <= true[:, None, 2])
        & (true[:, None, 1] <= cy[None])
        & (cy[None] <= true[:, None, 3])
    )
    return tp, int(inside.any(axis=1).sum())


def evaluate(
    handles_stage, artic_stage, fronts: list[Front], verbose: bool = False
) -> dict[str, float]:
    tp = n_pred = n_true = hits = 0
    correct = n_doors = 0
    seconds = cpu = 0.0
    by_kind: dict[str, list[int]] = {}
    for f in fronts:
        t0, c0 = time.perf_counter(), time.process_time()
        hs = handles_stage.detect(f, f.gt_boxes, f.gt_labels)
        hinges = artic_stage.infer(f, f.gt_boxes, f.gt_labels, hs)
        seconds += time.perf_counter() - t0
        cpu += time.process_time() - c0
        for j, a in enumerate(f.gt_attrs):
            true = np.asarray(a.get("handles", np.zeros((0, 4)))).reshape(-1, 4)
            t, c = match_handles(hs[j], true)
            tp, hits = tp + t, hits + c
            n_pred, n_true = n_pred + len(hs[j]), n_true + len(true)
            if verbose:
                key = f"label{int(f.gt_labels[j])}"
                row = by_kind.setdefault(key, [0, 0, 0])
                row[0] += t
                row[1] += len(hs[j])
                row[2] += len(true)
            if int(f.gt_labels[j]) == 0 and a.get("hinge"):
                n_doors += 1
                correct += int(hinges[j] == a["hinge"])
    p = tp / max(n_pred, 1)
    r = tp / max(n_true, 1)
    out = {
        "precision": p,
        "recall": r,
        "f1": 2 * p * r / max(p + r, 1e-12),
        "center_hit": hits / max(n_true, 1),
        "hinge_acc": correct / max(n_doors, 1),
        "n_true_handles": float(n_true),
        "n_doors": float(n_doors),
        "seconds_per_front": seconds / max(len(fronts), 1),
        "cpu_per_front": cpu / max(len(fronts), 1),
    }
    if verbose:
        for k, (t, npred, ntrue) in sorted(by_kind.items()):
            print(f"  {k}: tp {t} pred {npred} true {ntrue}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-train", type=int, default=80)
    ap.add_argument("--n-test", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0, help="generator seed of the training fronts")
    ap.add_argument("--test-seed", type=int, default=1, help="generator seed of the test fronts")
    ap.add_argument("--depth", choices=("on", "off"), default="on")
    ap.add_argument("--cache", default="", help="folder to pickle the generated fronts in")
    ap.add_argument("--threshold", type=float, default=None, help="handle probability cut")
    ap.add_argument(
        "--handles",
        default="",
        help="extra handle parameters as a Python dict literal, e.g. \"{'thresholds': [0.25, 0.5]}\"",
    )
    ap.add_argument(
        "--test-jitter",
        type=float,
        default=0.0,
        help="move the test boxes' sides by a Laplace draw of this scale times the box's size "
        "(0.032: as far as the main job's selected boxes lie from the true ones, median 2 %%)",
    )
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args()
    use_depth = args.depth == "on"
    t0 = time.perf_counter()
    train = make_fronts(args.seed, args.n_train, args.cache)
    test = make_fronts(args.test_seed, args.n_test, args.cache)
    if not use_depth:
        train, test = [without_depth(f) for f in train], [without_depth(f) for f in test]
    print(f"fronts ready in {time.perf_counter() - t0:.1f}s")
    hcfg: dict = {"name": "learned"}
    if args.threshold is not None:
        hcfg["threshold"] = args.threshold
    if args.handles:
        hcfg.update(ast.literal_eval(args.handles))
    handles = HANDLES.build(hcfg, use_depth=use_depth)
    artic = ARTICULATION.build({"name": "learned"}, use_depth=use_depth)
    t0 = time.perf_counter()
    handles.fit(train)
    detected = [handles.detect(f, f.gt_boxes, f.gt_labels) for f in train]
    artic.fit_detected(train, detected)
    print(f"fit in {time.perf_counter() - t0:.1f}s ({handles.n_train_} handle candidates)")
    if args.test_jitter > 0:
        test = [jittered(f, args.test_jitter, k) for k, f in enumerate(test)]
    res = evaluate(handles, artic, test, args.verbose)
    print(
        f"depth {args.depth}  train seed {args.seed} n {args.n_train}  test seed "
        f"{args.test_seed} n {args.n_test}"
    )
    print(
        "handles: precision {precision:.3f} recall {recall:.3f} F1 {f1:.3f} center-hit "
        "{center_hit:.3f} ({n_true_handles:.0f} true)".format(**res)
    )
    print("hinge accuracy {hinge_acc:.3f} ({n_doors:.0f} doors)".format(**res))
    print(
        "detect+infer {:.4f} s per front (wall), {:.4f} s CPU (the machine may be shared: the "
        "CPU time is the steadier figure)".format(res["seconds_per_front"], res["cpu_per_front"])
    )


if __name__ == "__main__":
    main()
