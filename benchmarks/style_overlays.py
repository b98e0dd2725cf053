"""Two runs side by side on the fronts of chosen construction styles: ground truth | run A |
run B, each prediction panel under its image's score (misses dashed, false positives
crossed), one row per image.

    python benchmarks/style_overlays.py RUN_A_DIR RUN_B_DIR --root DATASET_DIR
        [--titles "trained on classic" "trained on real"] [--styles doors=shaker ...]
        [--per-style 1] [--out picture.png]

RUN_*_DIR are runs' output folders (``runs/outputs/<run id>``, with ``predictions.jsonl``)
scored on the same test set, DATASET_DIR that set (the dataset layout, with ``styles`` per
image, as ``styles=real`` writes it). For each ``KEY=VALUE`` of ``--styles`` (a key of an
image's ``styles``: doors, drawers, construction, handles, shelves, ...) the first
``--per-style`` images that have it (and doors, for a door style; drawers, for a drawer
style) are drawn.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from furniseg.app.visualize import (
    OVERLAY_KEYS,
    ImageScore,
    draw_boxes,
    image_score,
    label_strip,
    legend,
    mark_false_positives,
    mark_misses,
    save_png,
    side_by_side,
)
from furniseg.core.geometry import box_corners, xywh_to_xyxy
from furniseg.core.types import LABELS
from furniseg.data.coco import load_dataset


def _predictions(run: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    out = {}
    for line in (run / "predictions.jsonl").read_text().splitlines():
        rec = json.loads(line)
        boxes = xywh_to_xyxy(np.array([r["bbox"] for r in rec["results"]], dtype=float))
        labels = np.array([LABELS.index(r["label"]) for r in rec["results"]], dtype=np.int64)
        out[rec["image_id"]] = (boxes, labels)
    return out


def _panel(rgb: np.ndarray, gt, pred) -> tuple[np.ndarray, str, ImageScore]:  # noqa: ANN001
    boxes, labels = pred
    score = image_score(boxes, labels, gt.boxes, gt.labels)
    quads = box_corners(boxes)
    panel = draw_boxes(rgb, np.zeros((0, 4)), labels, quads=quads)
    mark_false_positives(panel, quads, score.false_pos)
    m = score.metrics
    text = (
        f"P {100 * m['structure/precision']:.0f} R {100 * m['structure/recall']:.0f} "
        f"F1 {100 * m['structure/f1']:.0f}, missed {len(score.missed)}"
    )
    return panel, text, score


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs=2, type=Path)
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--titles", nargs=2, default=["run A", "run B"])
    ap.add_argument(
        "--styles", nargs="+",
        default=["doors=shaker", "doors=raised", "doors=glass", "construction=face_frame"],
    )  # fmt: skip
    ap.add_argument("--per-style", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("style_overlays.png"))
    args = ap.parse_args()
    preds = [_predictions(r) for r in args.runs]
    samples = load_dataset(args.root)
    rows = []
    for want in args.styles:
        key, value = want.split("=", 1)
        # a piece's door style shows only where it has doors (likewise drawers)
        needs = {"doors": (0,), "drawers": (1,)}.get(key, (0, 1))
        chosen = [
            s for s in samples
            if (s.meta.get("styles") or {}).get(key) == value and np.isin(s.labels, needs).any()
        ]  # fmt: skip
        for s in chosen[: args.per_style]:
            gt_panel = draw_boxes(s.rgb, s.boxes, s.labels)
            panels, titles = [gt_panel], [f"{s.stem}, {want}: ground truth"]
            for title, p in zip(args.titles, preds, strict=True):
                panel, text, score = _panel(s.rgb, s, p[s.id])
                panels.append(panel)
                titles.append(f"{title}: {text}")
            mark_misses(gt_panel, s.boxes, score.missed)  # run B's misses
            rows.append(side_by_side(panels, titles, footer=None))
    if not rows:
        raise SystemExit("no image of the set has any of the styles asked for")
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 4), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    pic = np.vstack([*rows, legend(width, OVERLAY_KEYS)])
    note = f"misses dashed in the ground truth are {args.titles[1]}'s"
    save_png(args.out, np.vstack([label_strip(width, note), pic]))
    print(f"{len(rows)} images -> {args.out}")


if __name__ == "__main__":
    main()
