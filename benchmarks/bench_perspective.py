"""The whole method on fronts seen in perspective, against the same images seen head-on.

    python benchmarks/bench_perspective.py [--n 48] [--keystone 0.05 0.12] [--depth off]
                                           [--root DATASET_DIR] [--out DIR] [-- overrides]

The built-in generator only makes fronts parallel to the image plane. This benchmark takes
``--n`` images of a dataset (the built-in one, written with the datagen, or ``--root``),
warps each with a random keystone homography (one vertical side shortened by a share of
the height drawn from ``--keystone``, the top narrowed by up to half that share: a camera
looking at the front from the side and from above), and writes two datasets in the
dataset layout: the warped one, with its ``front_quad`` and every annotation box moved as
an annotator would draw them (the axis-aligned bounds of the warped element), and the
plain one (the same images, unwarped). Then it runs the real command ``python -m
furniseg +energy=full data=coco data.root=...`` (4-fold) on each, in this order, and prints
structure P/R/F1, label accuracies, combined, pool recall and edges/f1 side by side.
Depth is off by default: warping a depth image does not change its values the way a real
oblique view would, so the RGB half of the method is the fair test.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lib_runs import run_furniseg  # noqa: E402

from furniseg.core.geometry import transform_boxes, transform_points, whole_image_quad  # noqa: E402

KEYS = [
    ("structure/precision", "P"),
    ("structure/recall", "R"),
    ("structure/f1", "F1"),
    ("label/acc_door", "door"),
    ("label/acc_drawer", "drawer"),
    ("label/acc_shelf", "shelf"),
    ("segmentation/combined", "comb"),
    ("proposals/recall", "pool rec"),
    ("edges/f1", "edges/f1"),
]


def keystone(w: int, h: int, rng: np.random.Generator, lo: float, hi: float) -> np.ndarray:
    """A homography of the whole image: one side shortened, the top narrowed."""
    a, b = rng.uniform(lo, hi), rng.uniform(0.0, hi / 2)
    src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    dst = src.copy()
    top, bottom = (1, 2) if rng.random() < 0.5 else (0, 3)
    dst[top, 1] += a * h
    dst[bottom, 1] -= a * h
    dst[0, 0] += b * w
    dst[1, 0] -= b * w
    return cv2.getPerspectiveTransform(src, dst).astype(np.float64)


def write_pair(root: Path, out: Path, n: int, lo: float, hi: float, seed: int) -> None:
    ann = json.loads((root / "annotations.json").read_text())
    images = sorted(ann["images"], key=lambda im: im["id"])[:n]
    keep = {im["id"] for im in images}
    boxes = [a for a in ann["annotations"] if a["image_id"] in keep]
    rest = {k: v for k, v in ann.items() if k not in ("images", "annotations")}
    rng = np.random.default_rng(seed)
    plain_imgs, warped_imgs, homs = [], [], {}
    for name in ("plain", "warped"):
        (out / name / "rgb").mkdir(parents=True, exist_ok=True)
    for im in images:
        w, h = im["width"], im["height"]
        rgb = cv2.imread(str(root / im["file_name"]), cv2.IMREAD_COLOR)
        if rgb is None:
            raise SystemExit(f"{root / im['file_name']}: cannot read")
        H = keystone(w, h, rng, lo, hi)
        homs[im["id"]] = H
        base = {k: v for k, v in im.items() if k not in ("depth_file", "depth_scale")}
        shutil.copy(root / im["file_name"], out / "plain" / im["file_name"])
        warped = cv2.warpPerspective(rgb, H, (w, h), borderMode=cv2.BORDER_REPLICATE)
        cv2.imwrite(str(out / "warped" / im["file_name"]), warped)
        quad = np.asarray(im.get("front_quad") or whole_image_quad(w, h), dtype=np.float64)
        plain_imgs.append(base | {"front_quad": quad.tolist()})
        warped_imgs.append(base | {"front_quad": transform_points(quad, H).tolist()})
    warped_boxes = []
    for a in boxes:
        # an annotator's box of the warped element: the bounds of its warped corners
        x, y, bw, bh = a["bbox"]
        x0, y0, x1, y1 = transform_boxes(np.array([x, y, x + bw, y + bh]), homs[a["image_id"]])[0]
        bbox = [float(x0), float(y0), float(x1 - x0), float(y1 - y0)]
        warped_boxes.append(a | {"bbox": bbox, "area": bbox[2] * bbox[3]})
    for name, imgs, anns in (("plain", plain_imgs, boxes), ("warped", warped_imgs, warped_boxes)):
        doc = rest | {"images": imgs, "annotations": anns}
        (out / name / "annotations.json").write_text(json.dumps(doc))


def run(data: Path, cwd: Path, depth: str, extra: list[str]) -> dict[str, float]:
    args = ["+energy=full", f"depth={depth}", "data=coco", f"data.root={data}", *extra]
    return run_furniseg(cwd, args)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=48)
    ap.add_argument("--keystone", type=float, nargs=2, default=[0.05, 0.12])
    ap.add_argument("--depth", default="off", choices=["on", "off"])
    ap.add_argument("--root", default="", help="a dataset folder (default: the built-in set)")
    ap.add_argument("--out", default="", help="keep the datasets and runs here")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("overrides", nargs="*", help="more furniseg overrides (after --)")
    args = ap.parse_args()
    work = Path(args.out or tempfile.mkdtemp(prefix="furniseg-perspective-")).resolve()
    root = Path(args.root).resolve() if args.root else work / "source"
    if not args.root and not (root / "annotations.json").exists():
        subprocess.run([sys.executable, "-m", "furniseg.datagen", f"out={root}",
                        f"n={args.n}", "seed=0"], check=True)  # fmt: skip
    write_pair(root, work / "data", args.n, *args.keystone, args.seed)
    results = {}
    for name in ("plain", "warped"):
        results[name] = run(work / "data" / name, work / f"run_{name}", args.depth, args.overrides)
    print(f"\n{args.n} images, keystone {args.keystone[0]:g}-{args.keystone[1]:g} of the "
          f"height, depth {args.depth}; datasets and runs in {work}")  # fmt: skip
    print("| view | " + " | ".join(short for _, short in KEYS) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for name, m in results.items():
        print(f"| {name} | " + " | ".join(f"{m.get(k, float('nan')):.3f}" for k, _ in KEYS) + " |")


if __name__ == "__main__":
    main()
