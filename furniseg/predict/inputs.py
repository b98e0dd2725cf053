"""What to segment: one image, a folder of images, or a dataset in the dataset layout.

Depth files are matched to images by stem, from ``depth=`` (a folder, or a file for a single
image) or else the ``depth`` folder next to the images' folder (``rgb/../depth``). A dataset
(a folder with ``annotations.json``) brings its own ids, depth files, depth scales, front
quads and ground truth, so it is also evaluated.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from furniseg.core.errors import InputError
from furniseg.core.geometry import check_quad, xywh_to_xyxy
from furniseg.core.metric import Intrinsics
from furniseg.core.types import LABELS, Sample
from furniseg.data.coco import annotation_attrs
from furniseg.predict.reading import DEPTH_EXTS, IMAGE_EXTS, WORK_MAX_SIDE, read_depth, read_image


@dataclass
class Item:
    """One image to segment, before its files are read."""

    image_id: int
    stem: str  # output name, unique within the batch
    image: Path
    depth: Path | None = None
    depth_scale: float = 1000.0
    front_quad: np.ndarray | None = None  # original image pixels
    boxes: np.ndarray | None = None  # ground truth (datasets only)
    labels: np.ndarray | None = None
    attrs: list[dict[str, Any]] = field(default_factory=list)  # robot-ready truth (datasets)
    intrinsics: dict[str, float] | None = None  # {fx, fy, cx, cy}, original image pixels
    file_name: str = ""
    error: str = ""  # a problem found while listing (reported when the item comes up)


@dataclass
class Inputs:
    items: list[Item]
    dataset: Path | None = None  # set when the input is a dataset (then it is evaluated)
    notes: list[str] = field(default_factory=list)

    @property
    def has_truth(self) -> bool:
        return self.dataset is not None


def _depth_for(stem: str, folder: Path | None) -> Path | None:
    if folder is None or not folder.is_dir():
        return None
    for ext in DEPTH_EXTS:
        for cand in (folder / f"{stem}{ext}", folder / f"{stem}{ext.upper()}"):
            if cand.is_file():
                return cand
    return None


def _unique_stems(paths: list[Path]) -> list[str]:
    stems = [p.stem for p in paths]
    dup = {s for s in stems if stems.count(s) > 1}
    return [p.name.replace(".", "_") if p.stem in dup else p.stem for p in paths]


def discover(input_path: str, depth: str | None = None, front: np.ndarray | None = None) -> Inputs:
    """The items of ``input=``; InputError when the input itself does not exist."""
    p = Path(input_path).expanduser()
    if not p.exists():
        raise InputError(f"input {p}: no such file or folder")
    depth_arg = Path(depth).expanduser() if depth else None
    if depth_arg is not None and not depth_arg.exists():
        raise InputError(f"depth {depth_arg}: no such file or folder")
    if p.is_dir() and (p / "annotations.json").is_file():
        inputs = read_dataset(p, depth_arg)
        if front is not None:
            for it in inputs.items:
                it.front_quad = front
        return inputs
    if p.is_dir():
        images = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in IMAGE_EXTS)
        if not images:
            raise InputError(f"input {p}: no images ({', '.join(IMAGE_EXTS)}) in the folder")
        depth_dir = depth_arg if depth_arg is not None else p.parent / "depth"
        if depth_dir.resolve() == p.resolve():
            depth_dir = None
        items = [
            Item(
                image_id=i + 1,
                stem=stem,
                image=f,
                depth=_depth_for(f.stem, depth_dir),
                front_quad=front,
                file_name=f.name,
            )
            for i, (f, stem) in enumerate(zip(images, _unique_stems(images), strict=True))
        ]
        return Inputs(items)
    if depth_arg is not None and depth_arg.is_file():
        dfile = depth_arg
    else:
        dfile = _depth_for(
            p.stem, depth_arg if depth_arg is not None else p.parent.parent / "depth"
        )
    return Inputs(
        [Item(image_id=1, stem=p.stem, image=p, depth=dfile, front_quad=front, file_name=p.name)]
    )


def _category_labels(coco: dict[str, Any], where: str) -> dict[int, int]:
    out = {}
    for c in coco.get("categories") or [{"id": i + 1, "name": n} for i, n in enumerate(LABELS)]:
        if c.get("name") not in LABELS:
            raise InputError(
                f"{where}: category {c.get('name')!r} is not one of {', '.join(LABELS)}"
            )
        out[int(c["id"])] = LABELS.index(c["name"])
    return out


def read_dataset(root: Path, depth_arg: Path | None = None) -> Inputs:
    """Items of a dataset in the dataset layout; a bad entry becomes an item with an error."""
    where = f"{root / 'annotations.json'}"
    try:
        coco = json.loads((root / "annotations.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{where}: not readable JSON ({exc})") from exc
    if not isinstance(coco, dict) or not isinstance(coco.get("images"), list):
        raise InputError(f"{where}: expected COCO detection JSON with an 'images' list")
    cats = _category_labels(coco, where)
    anns: dict[int, list[dict[str, Any]]] = {}
    for a in coco.get("annotations") or []:
        anns.setdefault(a.get("image_id"), []).append(a)
    items, seen = [], set()
    for k, im in enumerate(coco["images"]):
        name = str(im.get("file_name", ""))
        item = Item(
            image_id=int(im.get("id", k)),
            stem=Path(name).stem or f"image{k}",
            image=root / name,
            file_name=name,
        )
        if item.stem in seen:
            item.stem = name.replace("/", "_").replace(".", "_")
        seen.add(item.stem)
        try:
            if not name:
                raise InputError(f"{where}: images[{k}] has no file_name")
            item.depth_scale = float(im.get("depth_scale", 1000.0))
            if not item.depth_scale > 0:
                raise InputError(f"{where}: images[{k}].depth_scale must be > 0")
            if depth_arg is not None:
                item.depth = _depth_for(item.stem, depth_arg)
            elif im.get("depth_file"):
                item.depth = root / str(im["depth_file"])
            if im.get("front_quad") is not None:
                item.front_quad = np.asarray(im["front_quad"], dtype=np.float64)
            mine = anns.get(im.get("id"), [])
            boxes = np.asarray([a["bbox"] for a in mine], dtype=np.float64).reshape(-1, 4)
            item.boxes = xywh_to_xyxy(boxes)
            item.labels = np.asarray([cats[int(a["category_id"])] for a in mine], dtype=np.int64)
            item.attrs = [
                annotation_attrs(a, f"{where}: annotation id={a.get('id')}") for a in mine
            ]
            if im.get("intrinsics") is not None:
                item.intrinsics = dict(im["intrinsics"])
        except (KeyError, TypeError, ValueError) as exc:
            item.error = f"{where}: entry of {name or f'images[{k}]'} is malformed ({type(exc).__name__}: {exc})"
        except InputError as exc:
            item.error = str(exc)
        items.append(item)
    if not items:
        raise InputError(f"{where}: the dataset has no images")
    return Inputs(items, dataset=root)


@dataclass
class Loaded:
    """An item's files, read and checked; ``sample`` is what the pipeline sees (possibly
    downscaled by ``scale`` = (sx, sy)), ``rgb`` the original image for pictures."""

    sample: Sample
    rgb: np.ndarray
    scale: tuple[float, float] = (1.0, 1.0)


def load(
    item: Item,
    use_depth: bool,
    max_pixels: int,
    depth_nan: str = "error",
    from_dataset: bool = False,
) -> Loaded:
    """Read and check an item's image, depth and quad (InputError naming the file)."""
    if item.error:
        raise InputError(item.error)
    rgb = read_image(item.image, max_pixels, exif=not from_dataset)
    h, w = rgb.shape[:2]
    depth = None
    if use_depth:
        if item.depth is None:
            raise InputError(
                f"{item.image}: no depth file with stem {item.image.stem!r} (the model uses "
                "depth; pass depth=DIR)"
            )
        depth = read_depth(item.depth, (h, w), item.depth_scale, depth_nan)
    quad = None
    if item.front_quad is not None:
        quad = check_quad(item.front_quad, w, h, where=f"{item.image}: front quad")
    boxes = item.boxes if item.boxes is not None else np.zeros((0, 4))
    labels = item.labels if item.labels is not None else np.zeros(0, dtype=np.int64)
    attrs = [dict(a) for a in item.attrs]
    k = Intrinsics.of({"intrinsics": item.intrinsics}, w, h)  # checked, else the default
    s = min(1.0, WORK_MAX_SIDE / max(h, w))
    work, scale = rgb, (1.0, 1.0)
    if s < 1.0:
        size = (max(int(round(w * s)), 1), max(int(round(h * s)), 1))
        scale = (size[0] / w, size[1] / h)
        work = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
        if depth is not None:
            depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)  # keeps 0 = no reading
        quad = quad * np.array(scale) if quad is not None else None
        boxes = boxes * np.array(scale * 2)
        for a in attrs:
            if "handles" in a:
                a["handles"] = np.asarray(a["handles"]) * np.array(scale * 2)
    # the camera of the image the pipeline sees: intrinsics scale with the pixels
    sx, sy = scale
    intrinsics = {"fx": k.fx * sx, "fy": k.fy * sy, "cx": k.cx * sx, "cy": k.cy * sy}
    sample = Sample(
        id=item.image_id,
        stem=item.stem,
        rgb=work,
        depth=depth,
        front_quad=quad,
        boxes=boxes,
        labels=labels,
        file_name=item.file_name,
        meta={"intrinsics": intrinsics},
        attrs=attrs if len(attrs) == len(boxes) else [],
    )
    return Loaded(sample=sample, rgb=rgb, scale=scale)
