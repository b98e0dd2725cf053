"""Predictions as COCO results (any COCO tool can score them) plus furniseg's own fields."""

from __future__ import annotations

from typing import Any

import numpy as np

from furniseg.core.geometry import xyxy_to_xywh
from furniseg.core.metric import FrontGeometry
from furniseg.core.types import CATEGORY_IDS, LABELS, Elements, Prediction


def _vec(v: np.ndarray, nd: int = 4) -> list[Any]:
    return np.round(np.asarray(v, dtype=np.float64), nd).tolist()


def plane_record(g: FrontGeometry) -> dict[str, Any]:
    """The front plane n . X = d of an image (camera frame), and whether it is in metres."""
    rec: dict[str, Any] = {
        "normal": _vec(g.plane.normal, 5),
        "distance": round(g.plane.distance, 4),
        "metric": bool(g.plane.metric),
        "intrinsics": {k: round(float(v), 3) for k, v in vars(g.intrinsics).items()},
    }
    if g.note:
        rec["note"] = g.note
    return rec


def front_record(pred: Prediction) -> dict[str, Any]:
    """The fronts an image was segmented on: their quads (image pixels; None = the whole
    image) and the finder's note, when it has one."""
    rec: dict[str, Any] = {
        "front_quads": [None if q is None else _vec(q, 2) for q in pred.front_quads]
    }
    if pred.front_note:
        rec["front_note"] = pred.front_note
    return rec


def element_records(e: Elements, g: FrontGeometry | None = None) -> list[dict[str, Any]]:
    """One dict per element: image box, label, the three label probabilities, quad,
    rectified-frame box and, where the optimizer gives it, the confidence; its motion, its
    handles' image boxes and a door's hinge side; with ``g`` its corners, handle centres
    and joint in the camera frame (``units`` "m", or "front" without depth)."""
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
        if e.front_index is not None:
            rec["front"] = int(e.front_index[i])
        rec["motion"] = e.motions[i]
        if i < len(e.handles):
            rec["handles_xyxy"] = _vec(e.handles[i], 2)
        if i < len(e.hinges) and e.hinges[i]:
            rec["hinge"] = e.hinges[i]
        if g is not None:
            rec["units"] = "m" if g.plane.metric else "front"
            rec["corners_3d"] = _vec(g.corners[i])
            rec["handle_centres_3d"] = _vec(g.handle_centres[i])
            j = g.joints[i]
            if j is not None:
                rec["joint"] = {"type": j.kind, "origin": _vec(j.origin), "axis": _vec(j.axis, 5)}
        recs.append(rec)
    return recs


def coco_results(e: Elements, g: FrontGeometry | None = None) -> list[dict[str, Any]]:
    xywh = xyxy_to_xywh(e.boxes)
    out = []
    for i, rec in enumerate(element_records(e, g)):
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
