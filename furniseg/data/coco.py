"""The dataset layout (docs/reference.md): COCO ``annotations.json`` plus ``rgb/`` and ``depth/``.

``write_dataset`` writes samples; ``load_dataset`` reads any folder in the layout and stops
at the first problem with one :class:`InputError` naming the file and what is wrong.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from furniseg.core.errors import InputError
from furniseg.core.types import HINGES, LABELS, MOTIONS, Sample

CATEGORIES = [{"id": i + 1, "name": name} for i, name in enumerate(LABELS)]
_BOX_TOL = 0.5  # pixels a box may stick out of the image (rounding in other tools' exports)
_STD_IMAGE_KEYS = {"id", "file_name", "width", "height", "depth_file", "depth_scale", "front_quad"}


def _r(v: float) -> float:
    return round(float(v), 3)


def _attrs_out(attrs: dict[str, Any]) -> dict[str, Any]:
    """An element's recorded attributes as annotation fields (handles as ``[x, y, w, h]``)."""
    out: dict[str, Any] = {}
    if "handles" in attrs:
        out["handles"] = [
            [_r(x0), _r(y0), _r(x1 - x0), _r(y1 - y0)]
            for x0, y0, x1, y1 in np.asarray(attrs["handles"], dtype=np.float64).reshape(-1, 4)
        ]
    for key in ("motion", "hinge"):
        if attrs.get(key):
            out[key] = str(attrs[key])
    if "corners" in attrs:
        out["corners_3d"] = np.round(np.asarray(attrs["corners"], dtype=np.float64), 5).tolist()
    return out


def annotation_attrs(a: dict[str, Any], where: str) -> dict[str, Any]:
    """The optional robot-ready fields of one annotation, checked (docs/reference.md)."""
    out: dict[str, Any] = {}
    if "handles" in a:
        try:
            hb = np.asarray(a["handles"], dtype=np.float64).reshape(-1, 4)
        except (TypeError, ValueError):
            raise InputError(f"{where}: handles must be a list of [x, y, w, h] boxes") from None
        if (hb[:, 2:] <= 0).any() or not np.isfinite(hb).all():
            raise InputError(f"{where}: handles must have positive width and height")
        out["handles"] = np.c_[hb[:, :2], hb[:, :2] + hb[:, 2:]]
    for key, allowed in (("motion", MOTIONS), ("hinge", HINGES)):
        if key in a and a[key] is not None:
            if a[key] not in allowed:
                raise InputError(f"{where}: {key} {a[key]!r} is not one of {', '.join(allowed)}")
            out[key] = str(a[key])
    if a.get("corners_3d") is not None:
        try:
            corners = np.asarray(a["corners_3d"], dtype=np.float64).reshape(4, 3)
        except (TypeError, ValueError):
            raise InputError(f"{where}: corners_3d must be 4 [x, y, z] points in metres") from None
        if not np.isfinite(corners).all() or (corners[:, 2] <= 0).any():
            raise InputError(f"{where}: corners_3d must be finite, in front of the camera (z > 0)")
        out["corners"] = corners
    return out


def write_dataset(
    root: str | Path, samples: Iterable[Sample], info: dict[str, Any] | None = None
) -> int:
    """Write samples to ``root`` (rgb/<stem>.png, depth/<stem>.png in mm, annotations.json)."""
    root = Path(root)
    (root / "rgb").mkdir(parents=True, exist_ok=True)
    images, annotations = [], []
    for s in samples:
        rgb_name = f"rgb/{s.stem}.png"
        if not cv2.imwrite(str(root / rgb_name), cv2.cvtColor(s.rgb, cv2.COLOR_RGB2BGR)):
            raise InputError(f"{root / rgb_name}: cannot be written")
        entry: dict[str, Any] = {
            "id": int(s.id),
            "file_name": rgb_name,
            "width": s.width,
            "height": s.height,
        }
        if s.depth is not None:
            (root / "depth").mkdir(exist_ok=True)
            depth_name = f"depth/{s.stem}.png"
            mm = np.clip(np.rint(s.depth * 1000.0), 0, 65535).astype(np.uint16)
            cv2.imwrite(str(root / depth_name), mm)
            entry.update(depth_file=depth_name, depth_scale=1000)
        if s.front_quad is not None:
            entry["front_quad"] = [[_r(x), _r(y)] for x, y in s.front_quad]
        entry.update({k: v for k, v in s.meta.items() if k not in _STD_IMAGE_KEYS})
        images.append(entry)
        for i, (box, lab) in enumerate(zip(s.boxes, s.labels, strict=True)):
            x0, y0, x1, y1 = (_r(v) for v in box)
            ann: dict[str, Any] = {
                "id": len(annotations) + 1,
                "image_id": int(s.id),
                "category_id": int(lab) + 1,
                "bbox": [x0, y0, _r(x1 - x0), _r(y1 - y0)],
                "area": _r((x1 - x0) * (y1 - y0)),
                "iscrowd": 0,
            }
            if i < len(s.attrs):
                ann.update(_attrs_out(s.attrs[i]))
            annotations.append(ann)
    doc = {
        "info": info or {},
        "images": images,
        "annotations": annotations,
        "categories": CATEGORIES,
    }
    (root / "annotations.json").write_text(json.dumps(doc, indent=1))
    return len(images)


def read_rgb(path: Path) -> np.ndarray:
    """8-bit RGB from PNG/JPEG; grey is replicated to three channels, alpha is dropped."""
    if not path.is_file():
        raise InputError(f"{path}: missing image file")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{path}: cannot be read as an image")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise InputError(f"{path}: unsupported pixel type {img.dtype} (need 8-bit RGB)")
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    if img.shape[2] == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    raise InputError(f"{path}: {img.shape[2]} channels, expected 1, 3 or 4")


def read_depth(path: Path, scale: float, shape: tuple[int, int], rgb_path: Path) -> np.ndarray:
    if not path.is_file():
        raise InputError(f"{path}: missing depth file")
    d = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if d is None:
        raise InputError(f"{path}: cannot be read as a depth image")
    if d.ndim != 2:
        raise InputError(f"{path}: depth must have one channel, found {d.shape[2]}")
    if d.shape != shape:
        raise InputError(
            f"{path}: depth size {d.shape[1]}x{d.shape[0]} differs from image size "
            f"{shape[1]}x{shape[0]} of {rgb_path.name}"
        )
    out = d.astype(np.float32) / np.float32(scale)
    out[~np.isfinite(out) | (out < 0)] = 0.0
    return out


def _category_map(doc: dict[str, Any], ann_path: Path) -> dict[int, int]:
    """COCO category id -> label index, by name, so foreign id numbering still works."""
    cats = doc.get("categories") or CATEGORIES
    out = {}
    for c in cats:
        name = str(c.get("name", "")).lower()
        if name in LABELS:
            out[int(c["id"])] = LABELS.index(name)
    return out


def load_dataset(root: str | Path) -> list[Sample]:
    """Every image of a folder in the dataset layout, validated, in the file's order."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: not a folder")
    ann_path = root / "annotations.json"
    if not ann_path.is_file():
        raise InputError(f"{ann_path}: missing (a dataset folder needs annotations.json)")
    try:
        doc = json.loads(ann_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{ann_path}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or not doc.get("images"):
        raise InputError(f"{ann_path}: empty dataset (no images)")
    cat_map = _category_map(doc, ann_path)
    known = ", ".join(f"{LABELS[v]}={k}" for k, v in sorted(cat_map.items()))
    by_image: dict[int, list[dict[str, Any]]] = {}
    for a in doc.get("annotations", []):
        by_image.setdefault(int(a.get("image_id", -1)), []).append(a)
    image_ids: set[int] = set()
    for im in doc["images"]:
        if int(im.get("id", -1)) in image_ids:
            raise InputError(f"{ann_path}: image id {im.get('id')} appears twice in images[]")
        image_ids.add(int(im.get("id", -1)))
    for img_id, anns in by_image.items():
        if img_id not in image_ids:
            raise InputError(
                f"{ann_path}: annotation id={anns[0].get('id')} refers to unknown image_id {img_id}"
            )
    samples = []
    for im in doc["images"]:
        samples.append(
            _load_image(root, ann_path, im, by_image.get(int(im.get("id", -1)), []), cat_map, known)
        )
    return samples


def _load_image(
    root: Path,
    ann_path: Path,
    im: dict[str, Any],
    anns: list[dict[str, Any]],
    cat_map: dict[int, int],
    known: str,
) -> Sample:
    if "id" not in im or "file_name" not in im:
        raise InputError(f"{ann_path}: an images[] entry lacks 'id' or 'file_name': {im}")
    rgb_path = root / str(im["file_name"])
    rgb = read_rgb(rgb_path)
    h, w = rgb.shape[:2]
    if ("width" in im and int(im["width"]) != w) or ("height" in im and int(im["height"]) != h):
        raise InputError(
            f"{rgb_path}: size {w}x{h} differs from annotations.json ({im.get('width')}x{im.get('height')})"
        )
    depth = None
    if im.get("depth_file"):
        depth = read_depth(
            root / str(im["depth_file"]), float(im.get("depth_scale", 1000)), (h, w), rgb_path
        )
    quad = None
    if im.get("front_quad") is not None:
        quad = np.asarray(im["front_quad"], dtype=np.float64)
        if quad.shape != (4, 2):
            raise InputError(
                f"{ann_path}: front_quad of {im['file_name']} must be 4 [x, y] points, got shape {quad.shape}"
            )
    boxes, labels = [], []
    attrs: list[dict[str, Any]] = []
    for a in anns:
        cid = int(a.get("category_id", -1))
        if cid not in cat_map:
            raise InputError(
                f"{ann_path}: annotation id={a.get('id')} has unknown category_id {cid}; known: {known}"
            )
        x, y, bw, bh = (float(v) for v in a["bbox"])
        if (
            bw <= 0
            or bh <= 0
            or x < -_BOX_TOL
            or y < -_BOX_TOL
            or x + bw > w + _BOX_TOL
            or y + bh > h + _BOX_TOL
        ):
            raise InputError(
                f"{ann_path}: annotation id={a.get('id')} bbox {a['bbox']} lies outside image "
                f"{im['file_name']} ({w}x{h})"
            )
        boxes.append([max(x, 0.0), max(y, 0.0), min(x + bw, float(w)), min(y + bh, float(h))])
        labels.append(cat_map[cid])
        attrs.append(annotation_attrs(a, f"{ann_path}: annotation id={a.get('id')}"))
    return Sample(
        id=int(im["id"]),
        stem=Path(str(im["file_name"])).stem,
        rgb=rgb,
        depth=depth,
        front_quad=quad,
        boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
        labels=np.asarray(labels, dtype=np.int64),
        file_name=str(im["file_name"]),
        meta={k: v for k, v in im.items() if k not in _STD_IMAGE_KEYS},
        attrs=attrs if any(attrs) else [],
    )
