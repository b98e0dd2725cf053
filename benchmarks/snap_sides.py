"""What would ``refine=snap`` (moving each selected box's sides onto the image's edges) do to
a finished run's boxes?

    python benchmarks/snap_sides.py runs/outputs/RUN_ID [--root DATASET_DIR]
                                    [--reach 0.08] [--max-px 12] [--min-edge 0.1]

An offline test of the refine stage's parameters on a finished run (best one run with
``refine=none``: its boxes are the selection's): its ``predictions.jsonl`` and its test set (the
dataset layout; found as ``run_errors.py`` finds it). Each image's front is rectified again
from the quad the run used (``front_quads``, at the run's ``front.long_side``), the run's front
boxes are moved by ``furniseg.plugins.refine.snap`` with the given parameters -- what the
pipeline does after the selection -- and mapped back to the image.

Printed for the run's boxes and for the moved ones: precision, recall and F1 (IoU > 0.65,
one to one, in the image frame), how far the found elements' sides lie from the true ones
(p50/75/90, share of the box's size; and the signed median per side in pixels, predicted
minus true: negative left/top and positive right/bottom is a box larger than the element)
and, where the annotations carry ``corners_3d`` and the images depth, the median 3D corner
error of the found elements (``describe`` on the run's depth: the main job's
``geometry/corner_err_mm`` for the run's own boxes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from run_errors import dataset_root, side_offsets  # noqa: E402

from furniseg.core.geometry import box_corners, front_to_image, rectify  # noqa: E402
from furniseg.core.metric import Intrinsics, describe  # noqa: E402
from furniseg.core.types import LABELS  # noqa: E402
from furniseg.data.coco import load_dataset  # noqa: E402
from furniseg.plugins.refine.snap import SnapSides  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--root", default="")
    ap.add_argument("--reach", type=float, default=0.08)
    ap.add_argument("--max-px", type=int, default=12)
    ap.add_argument("--min-edge", type=float, default=0.1)
    args = ap.parse_args()
    root = dataset_root(args.run, args.root)
    cfg = json.loads((args.run / "config.json").read_text())
    long_side = int(cfg["front"]["long_side"])
    samples = {s.id: s for s in load_dataset(root)}
    snap = SnapSides(reach=args.reach, max_px=args.max_px, min_edge=args.min_edge)
    tally = {
        k: {"tp": 0, "pred": 0, "gt": 0, "rel": [], "px": [], "mm": []} for k in ("run", "moved")
    }
    for line in (args.run / "predictions.jsonl").read_text().splitlines():
        rec = json.loads(line)
        sample = samples[rec["image_id"]]
        gt = sample.boxes
        # per true box, its checked annotation fields ("corners", ...); none recorded: empty
        attrs = sample.attrs or [{}] * len(gt)
        elems = rec["elements"]
        boxes = np.asarray([e["bbox_xyxy"] for e in elems], float).reshape(-1, 4)
        moved = boxes.copy()
        quads = rec.get("front_quads") or [None]
        for f, quad in enumerate(quads):
            idx = [i for i, e in enumerate(elems) if e.get("front", 0) == f]
            if not idx:
                continue
            q = None if quad is None else np.asarray(quad, float)
            front = rectify(dataclasses.replace(sample, front_quad=q), long_side)
            fb = np.asarray([elems[i]["front_bbox_xyxy"] for i in idx], float)
            labels = np.asarray([LABELS.index(elems[i]["label"]) for i in idx])
            moved[idx] = front_to_image(snap.refine(front, fb, labels), front.H)[1]
        depth = sample.depth
        k = Intrinsics.of(sample.meta, sample.width, sample.height)
        quad = sample.front_quad
        for key, bx in (("run", boxes), ("moved", moved)):
            t = tally[key]
            pi, gi, d, rel = side_offsets(bx, gt)
            t["tp"] += len(pi)
            t["pred"] += len(bx)
            t["gt"] += len(gt)
            t["rel"].append(np.abs(rel))
            t["px"].append(d)
            has = [j for j, g in enumerate(gi) if attrs[g].get("corners") is not None]
            if depth is None or not has:
                continue
            n = len(pi)
            geo = describe(box_corners(bx[pi]), ["prismatic"] * n, [""] * n, [], k, depth, quad)
            for j in has:
                true_c = attrs[gi[j]]["corners"]
                t["mm"] += list(np.linalg.norm(geo.corners[j] - true_c, axis=1) * 1000.0)
    for key, t in tally.items():
        rel, px = np.concatenate(t["rel"]), np.concatenate(t["px"])
        p50, p75, p90 = np.percentile(rel, [50, 75, 90])
        signed = " ".join(f"{v:+.1f}" for v in np.median(px, axis=0))
        mm = f"{np.median(t['mm']):.1f} mm" if t["mm"] else "-"
        print(
            f"{key:5s}  P {t['tp'] / max(t['pred'], 1):.3f}  R {t['tp'] / max(t['gt'], 1):.3f}  "
            f"F1 {2 * t['tp'] / max(t['pred'] + t['gt'], 1):.3f}  sides off p50/75/90 "
            f"{p50:.3f} / {p75:.3f} / {p90:.3f}  signed px (l t r b) {signed}  corners {mm}"
        )


if __name__ == "__main__":
    main()
