"""Predict outputs, written as each image finishes (docs/reference.md: what was computed is kept).

``OUT/elements/<stem>.json``  one record per image: elements (image box, label, the three
                              label probabilities, confidence where the optimizer gives it,
                              quad in the original image, box in the rectified frame,
                              motion, handles, hinge side, corners, handle centres and
                              joint in the camera frame) and the front plane
``OUT/urdf/<stem>.urdf``      the front as an articulated model: doors on revolute joints about
                              their hinge axes, drawers on prismatic joints, in the camera frame
                              (metres with depth; ``urdf=false`` skips it)
``OUT/overlays/<stem>.png``   input (with the front quad) | [ground truth] | prediction |
                              rectified front
``OUT/predictions_coco.json`` COCO results of every finished image (rewritten each time)
``OUT/images.json``           the COCO ``images``/``categories`` the results refer to
``OUT/metrics.json``          datasets only: the metrics of docs/reference.md over the finished images

Every file is written to a temporary name and renamed, so an interrupt never leaves a
half-written file; a record's presence means its image is done.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from furniseg.app import visualize as vis
from furniseg.app.results import coco_results, element_records, front_record, plane_record
from furniseg.app.urdf import geometry_urdf
from furniseg.core import evaluation as ev
from furniseg.core.types import CATEGORY_IDS, LABELS, Elements, Prediction
from furniseg.predict.inputs import Item, Loaded

OVERLAY_MAX_SIDE = 640  # pictures are for looking at; the JSON has the exact numbers


def write_atomic(path: Path, data: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        if isinstance(data, str):
            tmp.write_text(data)
        else:
            tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:  # an interrupt between the write and the rename leaves no .tmp
        tmp.unlink(missing_ok=True)
        raise


def counts_to_json(c: ev.Counts) -> dict[str, Any]:
    return {
        f.name: (v.tolist() if isinstance(v, np.ndarray) else v)
        for f in dataclasses.fields(c)
        for v in [getattr(c, f.name)]
    }


def counts_from_json(d: dict[str, Any]) -> ev.Counts:
    c = ev.Counts()
    for f in dataclasses.fields(c):
        if f.name in d:
            v = d[f.name]
            array = "confusion" in f.name or f.name == "gt_per_class"
            setattr(c, f.name, np.asarray(v, dtype=np.int64) if array else v)
    return c


def rescale_elements(e: Elements, scale: tuple[float, float]) -> Elements:
    """Elements found on a downscaled copy, in the original image's pixels."""
    if scale == (1.0, 1.0):
        return e
    sx, sy = scale
    per = np.array([sx, sy, sx, sy])
    return dataclasses.replace(
        e,
        boxes=e.boxes / per,
        quads=e.quads / np.array([sx, sy]),
        handles=[h / per for h in e.handles],
    )


def _quad_list(q: np.ndarray | None) -> list[list[float]] | None:
    return (
        None if q is None else [[round(float(x), 3), round(float(y), 3)] for x, y in np.asarray(q)]
    )


def _front_record(pred: Prediction, scale: tuple[float, float]) -> dict[str, Any]:
    """The fronts segmented, in the original image's pixels."""
    rec = front_record(pred)
    rec["front_quads"] = [
        None if q is None else _quad_list(np.asarray(q) / np.array(scale)) for q in pred.front_quads
    ]
    return rec


def _urdf_name(stem: str) -> str:
    """A robot name from an image stem (URDF names are XML attribute values: keep them plain)."""
    return "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in stem) or "front"


def overlay_picture(
    rgb: np.ndarray,
    e: Elements,
    pred: Prediction,
    quad: np.ndarray | None,
    gt_boxes: np.ndarray | None,
    gt_labels: np.ndarray | None,
    loaded_scale: tuple[float, float] = (1.0, 1.0),
) -> np.ndarray:
    s = min(1.0, OVERLAY_MAX_SIDE / max(rgb.shape[:2]))
    small = rgb if s == 1.0 else cv2.resize(rgb, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    inp = np.ascontiguousarray(small.copy())
    quads = [q for q in pred.front_quads if q is not None] or ([quad] if quad is not None else [])
    if quads:  # the fronts segmented, in the original image's pixels
        vis.draw_quads(inp, [np.asarray(q) / np.array(loaded_scale) for q in quads], s)
    panels, titles = [inp], ["input" + (" + front quad" if quads else "")]
    prediction = vis.draw_boxes(small, np.zeros((0, 4)), e.labels, quads=e.quads * s)
    robot = any(len(h) for h in e.handles) or any(e.hinges)
    if robot:
        vis.draw_articulation(prediction, e.quads, e.handles, e.hinges, scale=s)
    score = None
    if gt_boxes is not None and len(gt_boxes):
        # a dataset's image: scored as the run's overlays are, misses and false positives marked
        score = vis.image_score(e.boxes, e.labels, gt_boxes, gt_labels)
        truth = vis.draw_boxes(small, np.asarray(gt_boxes) * s, gt_labels)
        vis.mark_misses(truth, np.asarray(gt_boxes) * s, score.missed)
        vis.mark_false_positives(prediction, e.quads * s, score.false_pos)
        panels.append(truth)
        titles.append("ground truth")
    panels.append(prediction)
    titles.append(f"prediction ({len(e)})")
    panels.append(vis.draw_boxes(pred.front.rgb, e.front_boxes, e.labels))
    titles.append("rectified front")
    if score is None:
        return vis.side_by_side(panels, titles)
    keys = vis.OVERLAY_KEYS + (vis.ROBOT_KEYS if robot else ())
    pic = vis.side_by_side(panels, titles, footer=lambda w: vis.legend(w, keys))
    return np.vstack([vis.label_strip(pic.shape[1], score.text), pic])


class Writer:
    """The output folder of one predict batch."""

    def __init__(
        self, out: Path, model_id: str, overwrite: bool = False, urdf: bool = True
    ) -> None:
        self.out = out
        self.model_id = model_id
        self.overwrite = overwrite
        self.urdf = urdf
        out.mkdir(parents=True, exist_ok=True)
        self.remove_partial()
        self.records: dict[str, dict[str, Any]] = {}

    def remove_partial(self) -> None:
        """Remove half-written files (``*.tmp``) a stopped batch may have left."""
        for stale in list(self.out.glob("*.tmp")) + list(self.out.glob("*/*.tmp")):
            stale.unlink(missing_ok=True)

    def record_path(self, item: Item) -> Path:
        return self.out / "elements" / f"{item.stem}.json"

    def done(self, item: Item) -> dict[str, Any] | None:
        """The record of an image finished by an earlier run with the same model and quad."""
        if self.overwrite:
            return None
        try:
            rec = json.loads(self.record_path(item).read_text())
        except (OSError, ValueError):
            return None
        same_quad = rec.get("front_quad") == _quad_list(item.front_quad)
        if rec.get("status") != "ok" or rec.get("model") != self.model_id or not same_quad:
            return None
        return rec

    def write(
        self, item: Item, loaded: Loaded, pred: Prediction, counts: ev.Counts | None
    ) -> dict[str, Any]:
        e = rescale_elements(pred.elements, loaded.scale)
        h, w = loaded.rgb.shape[:2]
        rec: dict[str, Any] = {
            "status": "ok",
            "file": str(item.image),
            "file_name": item.file_name,
            "image_id": item.image_id,
            "width": w,
            "height": h,
            "depth_file": str(item.depth) if item.depth is not None else None,
            "model": self.model_id,
            "front_quad": _quad_list(item.front_quad),
            "rectified_size": [pred.front.height, pred.front.width],
            "n_elements": len(e),
            "elements": element_records(e, pred.geometry),
            "results": coco_results(e, pred.geometry),
            **({"front_plane": plane_record(pred.geometry)} if pred.geometry else {}),
            **_front_record(pred, loaded.scale),
            "timings": {k: round(float(v), 4) for k, v in pred.timings.items()},
        }
        if counts is not None:
            rec["eval"] = counts_to_json(counts)
        picture = overlay_picture(
            loaded.rgb, e, pred, item.front_quad, item.boxes, item.labels, loaded.scale
        )
        ok, png = cv2.imencode(".png", cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
        if ok:
            write_atomic(self.out / "overlays" / f"{item.stem}.png", png.tobytes())
        if self.urdf and pred.geometry is not None:
            labels = [LABELS[int(k)] for k in e.labels]
            text = geometry_urdf(_urdf_name(item.stem), labels, pred.geometry)
            write_atomic(self.out / "urdf" / f"{item.stem}.urdf", text)
        # the record last: its presence marks the image as done
        write_atomic(self.record_path(item), json.dumps(rec, indent=1))
        return rec

    def add(self, item: Item, rec: dict[str, Any]) -> None:
        self.records[item.stem] = rec

    def flush(self, items: list[Item]) -> None:
        """Rewrite the COCO results of every finished image, in input order, with the
        batch's current image ids."""
        results, images = [], []
        for it in items:
            rec = self.records.get(it.stem)
            if rec is None:
                continue
            images.append(
                {
                    "id": it.image_id,
                    "file_name": it.file_name or rec.get("file_name", ""),
                    "width": rec.get("width"),
                    "height": rec.get("height"),
                }
            )
            results.extend({**r, "image_id": it.image_id} for r in rec.get("results", []))
        cats = [{"id": i, "name": n} for i, n in zip(CATEGORY_IDS, LABELS, strict=True)]
        write_atomic(self.out / "predictions_coco.json", json.dumps(results))
        write_atomic(
            self.out / "images.json", json.dumps({"images": images, "categories": cats}, indent=1)
        )

    def write_metrics(self, metrics: dict[str, float]) -> None:
        write_atomic(self.out / "metrics.json", json.dumps(metrics, indent=2, sort_keys=True))
