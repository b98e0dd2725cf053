"""Where a finished run fails: its misses and false positives by kind, and its recall by
label, element size, camera distance and furniture type.

    python benchmarks/run_errors.py runs/outputs/RUN_ID [--root DATASET_DIR] [--fold K]
                                    [--seams]

Reads the run's ``predictions.jsonl`` (every test image of every fold, as the experiment
runner writes it) and the test set's ``annotations.json`` (the dataset layout). The dataset
is found from the run's ``config.json`` (``data=synthetic``: its cache folder under
``runs/datasets/`` of the current directory or ``data.cache_dir``; ``data=coco``:
``data.root``; ``protocol=transfer``: ``test_data.root``) unless ``--root`` names it.

Boxes are compared in the image frame (the predictions' ``bbox`` against the annotations'),
one-to-one at IoU > 0.65 as the evaluation matches them; for the found ones it prints how far
their sides lie from the true ones (what the handle stage is handed). For fronts seen head-on this is the
evaluation's own result (the front frame is the image frame scaled), so the printed recall
equals the run's ``structure/recall`` — printed beside it as a check; in perspective the two
may differ a little. Error kinds as in ``bench_pipeline.py --errors`` (``error_kinds``): a
false positive is a *merge* (holds most of two or more true elements), a *fragment* (80 %
inside one), *shifted* (IoU 0.3-0.65), a *duplicate* or *other*; a miss is *merged*,
*fragmented*, *shifted* or *uncovered* (nothing selected overlaps it at IoU > 0.3).

``--seams`` asks whether a merge was the image's or the method's: for every two neighbouring
true elements (one directly above, below or beside the other, sharing most of a side) that
the run either *merged* (both missed, inside one merge false positive: a selected box
holding most of each, as ``error_kinds`` counts merged misses) or *separated* (both found),
it measures the seam between them in the image -- the grey level across the seam, the
median along its length (its middle 70 %, away from the corners), the largest deviation
within 2 px of the seam from the level 3-7 px either side -- and prints its distribution for
the two kinds of pair: a seam a few grey levels deep is one the image barely shows. With a
depth map (``depth_file``) the same profile is read from it, in millimetres (a step farther
at the seam); and it counts the merged elements on a merged seam under 2 grey levels --
misses the image does not show.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pipeline import error_kinds  # noqa: E402

from furniseg.core.errors import InputError  # noqa: E402
from furniseg.core.evaluation import match  # noqa: E402
from furniseg.core.geometry import xywh_to_xyxy  # noqa: E402
from furniseg.data.coco import read_depth  # noqa: E402

SIDE_BINS = [0, 20, 30, 45, 70, 100, np.inf]  # px, the element's shorter side in the image
AREA_BINS = [0, 0.02, 0.04, 0.08, 0.16, np.inf]  # element area / front area
DIST_BINS = [0, 1.5, 2.0, 2.5, 3.0, np.inf]  # metres (images that carry distance_m)


def dataset_root(run: Path, root: str) -> Path:
    """The test set's folder: ``root`` if given, else what the run's config says."""
    if root:
        return Path(root)
    cfg_path = run / "config.json"
    if not cfg_path.is_file():
        raise SystemExit(f"{run}: no config.json; name the dataset with --root DIR")
    cfg = json.loads(cfg_path.read_text())
    data = cfg.get("test_data") or cfg["data"]
    if data.get("root"):
        return Path(data["root"])
    if data.get("name") != "synthetic":
        raise SystemExit(f"{run}: cannot tell where data={data.get('name')} lives; use --root")
    from furniseg.data.params import GeneratorParams
    from furniseg.plugins.data.synthetic import SyntheticDataset

    kw = {k: v for k, v in data.items() if k != "name"}
    params: GeneratorParams = SyntheticDataset(**kw).params()
    base = Path(data.get("cache_dir") or Path.cwd() / "runs" / "datasets")
    return base / f"synthetic-{params.cache_key()}"


def side_offsets(
    boxes: np.ndarray, gt: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The found elements (``match`` at IoU > 0.65: predicted and true indices) and how far
    their sides (x0, y0, x1, y1) lie from the true ones, predicted minus true: in pixels,
    and as a share of the true box's width or height."""
    pi, gi = match(boxes, gt)
    px = boxes[pi] - gt[gi]
    size = np.c_[gt[gi, 2] - gt[gi, 0], gt[gi, 3] - gt[gi, 1]][:, [0, 1, 0, 1]]
    return pi, gi, px, px / np.maximum(size, 1e-9)


def binned(values: np.ndarray, hits: np.ndarray, edges: list[float], unit: str) -> str:
    parts = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (values >= lo) & (values < hi)
        if sel.any():
            top = "" if np.isinf(hi) else f"{hi:g}"
            parts.append(f"{lo:g}-{top}{unit}: {hits[sel].mean():.3f} ({int(sel.sum())})")
    return " | ".join(parts)


def grouped(rows: list[dict[str, Any]], hits: np.ndarray, key: str) -> str:
    """Recall (and count) per value of ``key``, in sorted order."""
    values = [r[key] for r in rows]
    return " | ".join(
        f"{v}: {hits[[x == v for x in values]].mean():.3f} ({values.count(v)})"
        for v in sorted(set(values))
    )


def analyse(run: Path, root: Path, fold: int | None = None, seams: bool = False) -> dict[str, Any]:
    """Counts and per-element rows of one run (see the module docstring); with ``seams``
    also ``"seams"``: the seam depth (``seam_contrast``) of every merged and every separated
    pair of neighbouring true elements."""
    ann_path = root / "annotations.json"
    if not ann_path.is_file():
        raise SystemExit(f"{root}: no annotations.json (use --root DATASET_DIR)")
    ann = json.loads(ann_path.read_text())
    names = {c["id"]: c["name"] for c in ann["categories"]}
    images = {im["id"]: im for im in ann["images"]}
    truth: dict[int, list[tuple[list[float], int]]] = defaultdict(list)
    for a in ann["annotations"]:
        truth[a["image_id"]].append((a["bbox"], a["category_id"]))
    fp_all: dict[str, int] = defaultdict(int)
    fn_all: dict[str, int] = defaultdict(int)
    fn_label: dict[tuple[str, str], int] = defaultdict(int)
    rows: list[dict[str, Any]] = []
    depth: dict[str, list[float]] = {"merged": [], "separated": []}
    offsets: list[np.ndarray] = []
    n_pred = n_images = 0
    for line in (run / "predictions.jsonl").read_text().splitlines():
        rec = json.loads(line)
        if fold is not None and rec.get("fold") != fold:
            continue
        im = images.get(rec["image_id"])
        if im is None:
            raise SystemExit(f"image_id {rec['image_id']} is not in {ann_path}: wrong --root?")
        n_images += 1
        boxes = xywh_to_xyxy([r["bbox"] for r in rec["results"]])
        n_pred += len(boxes)
        gt = xywh_to_xyxy([b for b, _ in truth[im["id"]]])
        labels = [names[c] for _, c in truth[im["id"]]]
        fp, fn, which, missed = error_kinds(boxes, gt)
        offsets.append(side_offsets(boxes, gt)[3])  # found elements: how far their sides lie
        for k, v in fp.items():
            fp_all[k] += v
        for k, v in fn.items():
            fn_all[k] += v
        miss = {g: kind for kind, g in missed}
        for g, kind in miss.items():
            fn_label[kind, labels[g]] += 1
        if seams:
            seam_depths(root, im, gt, miss, which, depth)
        quad = np.array(im.get("front_quad") or [[0, 0], [im["width"], im["height"]]], float)
        front_area = float(np.ptp(quad[:, 0]) * np.ptp(quad[:, 1])) or 1.0
        for g, (b, lab) in enumerate(zip(gt, labels, strict=True)):
            w, h = b[2] - b[0], b[3] - b[1]
            rows.append({
                "hit": g not in miss, "label": lab, "side": min(w, h),
                "area": w * h / front_area, "distance": im.get("distance_m"),
                "type": im.get("archetype"),
            })  # fmt: skip
    metrics_path = run / "metrics.json"
    run_recall = None
    if metrics_path.is_file() and fold is None:
        run_recall = json.loads(metrics_path.read_text()).get("structure/recall")
    res = {
        "fp": dict(fp_all), "fn": dict(fn_all), "fn_label": dict(fn_label), "rows": rows,
        "n_pred": n_pred, "n_images": n_images, "run_recall": run_recall,
        "offsets": np.concatenate(offsets) if offsets else np.zeros((0, 4)),
    }  # fmt: skip
    if seams:
        res["seams"] = depth
    return res


SEAM_LEVELS = (2, 4, 8)  # grey levels: "no seam to see" below these


def seam_contrast(
    gray: np.ndarray, a: np.ndarray, b: np.ndarray, horizontal: bool, signed: bool = False
) -> float | None:
    """Depth of the seam between true boxes ``a`` (above / left) and ``b`` in the map's
    units (grey levels; see the module docstring), ``signed``: the largest rise above the
    flanks (a depth map's gap is farther) instead of the largest deviation either way; None
    when it is too short or too near the image's border."""
    if horizontal:
        at, lo, hi, img = 0.5 * (a[3] + b[1]), max(a[0], b[0]), min(a[2], b[2]), gray
    else:
        at, lo, hi, img = 0.5 * (a[2] + b[0]), max(a[1], b[1]), min(a[3], b[3]), gray.T
    margin = 0.15 * (hi - lo)
    start, stop, c = int(np.ceil(lo + margin)), int(np.floor(hi - margin)), int(round(at))
    if stop - start < 5 or c - 8 < 0 or c + 8 >= img.shape[0]:
        return None
    prof = np.median(img[c - 8 : c + 9, start:stop].astype(np.float64), axis=1)
    flank = np.median(np.r_[prof[1:6], prof[-6:-1]])
    dev = prof[6:11] - flank
    return float(np.max(dev if signed else np.abs(dev)))


def neighbours(gt: np.ndarray, tol: float = 8.0) -> list[tuple[int, int, bool]]:
    """(i, j, horizontal seam) for true boxes j directly below (True) or right of (False)
    box i, within ``tol`` px, sharing more than half of the shorter one's side."""
    out = []
    for i, a in enumerate(gt):
        for j, b in enumerate(gt):
            if i == j:
                continue
            ow = min(a[2], b[2]) - max(a[0], b[0])
            oh = min(a[3], b[3]) - max(a[1], b[1])
            if abs(b[1] - a[3]) < tol and ow > 0.5 * min(a[2] - a[0], b[2] - b[0]):
                out.append((i, j, True))
            elif abs(b[0] - a[2]) < tol and oh > 0.5 * min(a[3] - a[1], b[3] - b[1]):
                out.append((i, j, False))
    return out


def seam_depths(
    root: Path,
    im: dict[str, Any],
    gt: np.ndarray,
    miss: dict[int, str],
    which: list[tuple[str, int, list[int]]],
    out: dict[str, list[float]],
) -> None:
    """Append to ``out`` the seam depth of one image's neighbouring true elements that the
    run *separated* (both found) or *merged* (both missed, one selected merge holding most of
    each: ``error_kinds``'s ``which``); with a depth map also their depth seams (mm, under
    ``"<kind> depth"``), and under ``"merged elements"`` each merged element's shallowest
    measured merged seam (under 2 grey levels the image cannot tell it from that neighbour)."""
    pairs = neighbours(gt)
    if not pairs:
        return
    img = cv2.imread(str(root / im["file_name"]), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise SystemExit(f"{root / im['file_name']}: cannot read the image")
    depth = None
    if im.get("depth_file"):
        try:  # metres, as the dataset loader reads it; the seams in millimetres
            depth = 1000.0 * read_depth(
                root / str(im["depth_file"]),
                float(im.get("depth_scale", 1000)),
                img.shape,
                root / str(im["file_name"]),
            ).astype(np.float64)
        except InputError as e:
            raise SystemExit(str(e)) from None
    merges = [set(elems) for kind, _, elems in which if kind == "merge"]
    seams_of: dict[int, list[float]] = defaultdict(list)
    for i, j, horizontal in pairs:
        if i not in miss and j not in miss:
            kind = "separated"
        elif i in miss and j in miss and any({i, j} <= m for m in merges):
            kind = "merged"
        else:
            continue
        v = seam_contrast(img, gt[i], gt[j], horizontal)
        if v is None:
            continue
        out[kind].append(v)
        if depth is not None:
            d = seam_contrast(depth, gt[i], gt[j], horizontal, signed=True)
            out.setdefault(f"{kind} depth", []).append(np.nan if d is None else d)
        if kind == "merged":
            seams_of[i].append(v)
            seams_of[j].append(v)
    for values in seams_of.values():
        out.setdefault("merged elements", []).append(min(values))


def report_seams(res: dict[str, list[float]]) -> None:
    for kind in ("merged", "separated"):
        a = np.asarray(res.get(kind, []))
        if not len(a):
            print(f"{kind} neighbours: none")
            continue
        q = " / ".join(f"{v:.1f}" for v in np.percentile(a, [10, 25, 50, 75, 90]))
        low = " / ".join(f"{(a < t).mean():.2f}" for t in SEAM_LEVELS)
        print(f"{kind} neighbours: {len(a)} pairs; seam depth (grey levels) p10/25/50/75/90 "
              f"{q}; share under {' / '.join(map(str, SEAM_LEVELS))}: {low}")  # fmt: skip
        d = np.asarray(res.get(f"{kind} depth", []), dtype=np.float64)
        if len(d) and np.isfinite(d).any():
            qd = " / ".join(f"{v:.1f}" for v in np.nanpercentile(d, [10, 25, 50, 75, 90]))
            print(f"  depth seam (mm farther) p10/25/50/75/90 {qd}")
    shallowest = np.asarray(res.get("merged elements", []))
    if len(shallowest):
        print(
            f"merged elements on a measured seam: {len(shallowest)}, of them on one under "
            f"{SEAM_LEVELS[0]} grey levels (not in the image): "
            f"{int((shallowest < SEAM_LEVELS[0]).sum())}"
        )


def report(res: dict[str, Any]) -> None:
    rows = res["rows"]
    if not rows:
        raise SystemExit("no true elements in the run's test images")
    hits = np.array([r["hit"] for r in rows])
    n_tp = int(hits.sum())
    prec = n_tp / res["n_pred"] if res["n_pred"] else 0.0
    check = (
        ""
        if res["run_recall"] is None
        else f" (the run's structure/recall {res['run_recall']:.3f})"
    )
    print(f"{res['n_images']} images, {len(rows)} true elements, {res['n_pred']} selected")
    print(f"recall {hits.mean():.3f}{check}, precision {prec:.3f}")
    fn_total = sum(res["fn"].values())
    fp_total = sum(res["fp"].values())
    print(f"misses {fn_total}: " + ", ".join(f"{k} {v}" for k, v in res["fn"].items()))
    for kind in res["fn"]:
        per = {lab: v for (k, lab), v in res["fn_label"].items() if k == kind}
        if per:
            print(f"  {kind}: " + ", ".join(f"{lab} {v}" for lab, v in sorted(per.items())))
    print(f"false positives {fp_total}: " + ", ".join(f"{k} {v}" for k, v in res["fp"].items()))
    off = np.abs(res["offsets"])
    if len(off):
        q = " / ".join(f"{v:.3f}" for v in np.percentile(off, [50, 75, 90]))
        print(f"found elements' sides off the true ones (share of the box's width or height), "
              f"p50/75/90: {q} ({len(off)} elements)")  # fmt: skip
    print("recall by label: " + grouped(rows, hits, "label"))
    side = np.array([r["side"] for r in rows])
    area = np.array([r["area"] for r in rows])
    print("recall by shorter side: " + binned(side, hits, SIDE_BINS, " px"))
    print("recall by share of the front: " + binned(area, hits, AREA_BINS, ""))
    if all(r["distance"] is not None for r in rows):
        dist = np.array([r["distance"] for r in rows], float)
        print("recall by distance: " + binned(dist, hits, DIST_BINS, " m"))
    if all(r["type"] is not None for r in rows):
        print("recall by furniture type: " + grouped(rows, hits, "type"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="the run's output folder, runs/outputs/RUN_ID")
    ap.add_argument("--root", default="", help="the test set's folder (annotations.json)")
    ap.add_argument("--fold", type=int, default=None, help="only this fold's test images")
    ap.add_argument("--seams", action="store_true", help="how visible merged / separated seams are")
    args = ap.parse_args()
    run = Path(args.run)
    if not (run / "predictions.jsonl").is_file():
        raise SystemExit(f"{run}: no predictions.jsonl (a run's folder is runs/outputs/RUN_ID)")
    res = analyse(run, dataset_root(run, args.root), args.fold, seams=args.seams)
    report(res)
    if args.seams:
        report_seams(res["seams"])


if __name__ == "__main__":
    main()
