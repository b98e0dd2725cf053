"""Would moving the selected boxes' sides onto the image's edges make them truer?

    python benchmarks/snap_sides.py runs/outputs/RUN_ID [--root DATASET_DIR]
                                    [--reach 0.05] [--max-px 8] [--min-edge 0.1]

An offline test on a finished run (its ``predictions.jsonl``, boxes in the image frame) and
its test set (the dataset layout; found as ``run_errors.py`` finds it). Each side of every
predicted box is moved to the innermost strong edge near it: the edge strength across the
side (the grey image's gradient over its 95th percentile) averaged over the side's middle 80 %, at every whole-pixel position within ``--reach``
times the box's size (at least 2, at most ``--max-px`` px) either side; of the local maxima
at least half the strongest, the one farthest inside the box, placed to a fraction of a
pixel. A gap between two fronts has an edge on each side; the element's face ends at the
inner one. A side with no edge above
``--min-edge`` stays.

Printed for the run's boxes and for the moved ones: precision, recall and F1 (IoU > 0.65,
one to one), how far the found elements' sides lie from the true ones (p50/75/90, share of
the box's size; and the signed median per side in pixels, predicted minus true: negative
left/top and positive right/bottom is a box larger than the element) and, where the
annotations carry ``corners_3d`` and the images depth, the median 3D corner error of the
found elements (``describe`` on the run's depth: the main job's ``geometry/corner_err_mm``
for the run's own boxes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from run_errors import dataset_root, side_offsets  # noqa: E402

from furniseg.core.geometry import box_corners, xywh_to_xyxy  # noqa: E402
from furniseg.core.metric import Intrinsics, describe  # noqa: E402
from furniseg.data.coco import read_depth, read_rgb  # noqa: E402
from furniseg.plugins.objectness.cues import smoothed, soft_gradients  # noqa: E402


def gradients(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|d/dx|, |d/dy| of the grey image as the objectness cues read them (smoothed, σ = 1
    px, over the 95th percentile of each) but not clipped: a side is placed on the peak,
    which clipping would flatten."""
    return soft_gradients(smoothed(gray), clip=False)


def snapped(
    boxes: np.ndarray, gx: np.ndarray, gy: np.ndarray, reach: float, max_px: int, min_edge: float
) -> np.ndarray:
    """The boxes (N, 4 xyxy) with each side moved to the innermost strong edge near it."""
    h, w = gx.shape
    cols = np.zeros((h + 1, w))
    cols[1:] = np.cumsum(gx, axis=0)  # vertical sides read |d/dx| down a column
    rows = np.zeros((h, w + 1))
    rows[:, 1:] = np.cumsum(gy, axis=1)
    out = boxes.copy()
    for b, (x0, y0, x1, y1) in enumerate(boxes):
        bw, bh = x1 - x0, y1 - y0
        ya, yb = max(int(round(y0 + 0.1 * bh)), 0), int(round(y1 - 0.1 * bh))
        xa, xb = max(int(round(x0 + 0.1 * bw)), 0), int(round(x1 - 0.1 * bw))
        yb, xb = min(max(yb, ya + 1), h), min(max(xb, xa + 1), w)
        for k, (pos, size) in enumerate(((x0, bw), (y0, bh), (x1, bw), (y1, bh))):
            vertical = k % 2 == 0
            r = int(min(max_px, max(2, reach * size)))
            base = int(round(pos))
            prof = np.zeros(2 * r + 1)
            for i, p in enumerate(range(base - r, base + r + 1)):
                if vertical and 0 <= p < w:
                    prof[i] = (cols[yb, p] - cols[ya, p]) / (yb - ya)
                elif not vertical and 0 <= p < h:
                    prof[i] = (rows[p, xb] - rows[p, xa]) / (xb - xa)
            top = prof.max()
            if top < min_edge:
                continue
            up = np.r_[True, prof[1:] >= prof[:-1]] & np.r_[prof[:-1] >= prof[1:], True]
            peaks = np.flatnonzero(up & (prof >= 0.5 * top))
            i = peaks.max() if k < 2 else peaks.min()  # inside: right of a left side, ...
            # the peak to a fraction of a pixel (a parabola through it and its neighbours: a
            # step between two pixels gives two equal values, and the side lies between
            # them), then from the pixel's centre to the box's pixel-edge coordinates
            frac = 0.0
            if 0 < i < 2 * r:
                a, c, e = prof[i - 1], prof[i], prof[i + 1]
                den = a - 2.0 * c + e
                frac = 0.5 * (a - e) / den if den < -1e-12 else 0.0
            out[b, k] = base - r + i + frac + 0.5
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--root", default="")
    ap.add_argument("--reach", type=float, default=0.05)
    ap.add_argument("--max-px", type=int, default=8)
    ap.add_argument("--min-edge", type=float, default=0.1)
    args = ap.parse_args()
    root = dataset_root(args.run, args.root)
    ann = json.loads((root / "annotations.json").read_text())
    images = {im["id"]: im for im in ann["images"]}
    truth: dict[int, list[dict]] = {}
    for a in ann["annotations"]:
        truth.setdefault(a["image_id"], []).append(a)
    tally = {
        k: {"tp": 0, "pred": 0, "gt": 0, "rel": [], "px": [], "mm": []} for k in ("run", "moved")
    }
    for line in (args.run / "predictions.jsonl").read_text().splitlines():
        rec = json.loads(line)
        im = images[rec["image_id"]]
        anns = truth.get(im["id"], [])
        gt = xywh_to_xyxy([a["bbox"] for a in anns])
        boxes = xywh_to_xyxy([r["bbox"] for r in rec["results"]])
        rgb_path = root / im["file_name"]
        rgb = read_rgb(rgb_path)
        gx, gy = gradients(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        depth = None
        if im.get("depth_file"):
            scale = float(im.get("depth_scale", 1000))
            depth = read_depth(root / im["depth_file"], scale, rgb.shape[:2], rgb_path)
        k = Intrinsics.of(im, rgb.shape[1], rgb.shape[0])
        quad = np.asarray(im["front_quad"], float) if im.get("front_quad") else None
        moved = snapped(boxes, gx, gy, args.reach, args.max_px, args.min_edge)
        for key, bx in (("run", boxes), ("moved", moved)):
            t = tally[key]
            pi, gi, d, rel = side_offsets(bx, gt)
            t["tp"] += len(pi)
            t["pred"] += len(bx)
            t["gt"] += len(gt)
            t["rel"].append(np.abs(rel))
            t["px"].append(d)
            has = [j for j, g in enumerate(gi) if anns[g].get("corners_3d") is not None]
            if depth is None or not has:
                continue
            n = len(pi)
            geo = describe(box_corners(bx[pi]), ["prismatic"] * n, [""] * n, [], k, depth, quad)
            for j in has:
                true_c = np.asarray(anns[gi[j]]["corners_3d"], float).reshape(4, 3)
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
