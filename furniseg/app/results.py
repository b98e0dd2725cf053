"""Predictions as COCO results (any COCO tool can score them) plus furniseg's own fields."""

from __future__ import annotations

from typing import Any

from furniseg.core.geometry import xyxy_to_xywh
from furniseg.core.types import CATEGORY_IDS, LABELS, Elements


def element_records(e: Elements) -> list[dict[str, Any]]:
    """One dict per element: image box, label, the three label probabilities, quad,
    rectified-frame box and, where the optimizer gives it, the confidence."""
    recs = []
    for i in range(len(e)):
        rec: dict[str, Any] = {
            "bbox_xyxy": [round(float(v), 2) for v in e.boxes[i]],
            "label": LABELS[int(e.labels[i])],
            "probs": {name: round(float(p), 4) for name, p in zip(LABELS, e.probs[i], strict=True)},
            "quad": [[round(float(x), 2), round(float(y), 2)] for x, y in e.quads[i]],
            "front_bbox_xyxy": [round(float(v), 2) for v in e.front_boxes[i]],
        }
        if e.confidence is not None:
            rec["confidence"] = round(float(e.confidence[i]), 4)
        recs.append(rec)
    return recs


def coco_results(e: Elements) -> list[dict[str, Any]]:
    xywh = xyxy_to_xywh(e.boxes)
    out = []
    for i, rec in enumerate(element_records(e)):
        out.append(
            {
                "image_id": int(e.sample_id),
                "category_id": CATEGORY_IDS[int(e.labels[i])],
                "bbox": [round(float(v), 2) for v in xywh[i]],
                "score": round(float(e.scores[i]), 4),
                **{k: v for k, v in rec.items() if k != "bbox_xyxy"},
            }
        )
    return out
