"""Pictures of a dataset: a contact sheet with the ground truth drawn and an RGB/depth/GT
triple. ``python -m furniseg.data.pictures [out=docs/images] [n=160] [seed=0]``;
``... aa=INDEX [seed=1]`` instead writes the front of image INDEX rendered with one ray per
pixel beside 3 x 3 rays per pixel (``supersample``), enlarged 3 x; ``... sheets=styles
[n=6]`` one row per construction style (``style_sheets``)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from furniseg.core.types import Sample
from furniseg.data.params import GeneratorParams

COLORS = {
    0: (230, 60, 40),
    1: (40, 170, 60),
    2: (40, 100, 240),
}  # door red, drawer green, shelf blue


def draw_gt(s: Sample, thickness: int = 2) -> np.ndarray:
    img = s.rgb.copy()
    if s.front_quad is not None:
        cv2.polylines(img, [np.rint(s.front_quad).astype(np.int32)], True, (255, 220, 0), 1)
    for box, lab in zip(s.boxes, s.labels, strict=True):
        x0, y0, x1, y1 = np.rint(box).astype(int)
        cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), COLORS[int(lab)], thickness)
    return img


def depth_colour(
    depth: np.ndarray | None, shape: tuple[int, int], quad: np.ndarray | None = None
) -> np.ndarray:
    """Turbo colour map stretched over the front's depth range (missing readings black)."""
    if depth is None:
        return np.zeros((*shape, 3), np.uint8)
    valid = depth > 0
    region = valid.copy()
    if quad is not None:
        (x0, y0), (x1, y1) = np.floor(quad[0]).astype(int), np.ceil(quad[2]).astype(int)
        inside = np.zeros_like(valid)
        inside[max(y0, 0) : y1, max(x0, 0) : x1] = True
        region &= inside
    lo, hi = np.percentile(depth[region], [1, 99]) if region.any() else (0.0, 1.0)
    d8 = (np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1) * 255).astype(np.uint8)
    col = cv2.cvtColor(cv2.applyColorMap(d8, cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)
    col[~valid] = 0
    return col


def contact_sheet(samples: Sequence[Sample], cols: int = 16, thumb: int = 120) -> np.ndarray:
    th = thumb * 3 // 4
    rows = -(-len(samples) // cols)
    sheet = np.full((rows * th, cols * thumb, 3), 255, np.uint8)
    for k, s in enumerate(samples):
        img = cv2.resize(draw_gt(s, 5), (thumb, th), interpolation=cv2.INTER_AREA)
        r, c = divmod(k, cols)
        sheet[r * th : (r + 1) * th, c * thumb : (c + 1) * thumb] = img
    return sheet


def triple(s: Sample) -> np.ndarray:
    return np.concatenate(
        [s.rgb, depth_colour(s.depth, s.rgb.shape[:2], s.front_quad), draw_gt(s, 2)], axis=1
    )


def supersample_pair(params: GeneratorParams, index: int, zoom: int = 3) -> np.ndarray:
    """The front of image ``index`` with one ray per pixel (left) and 3 x 3 (right)."""
    from dataclasses import replace

    from furniseg.data.generator import generate_sample

    one = generate_sample(replace(params, supersample=1), index)
    nine = generate_sample(replace(params, supersample=3), index)
    q = one.front_quad if one.front_quad is not None else np.array([[0, 0], one.rgb.shape[1::-1]])
    (x0, y0), (x1, y1) = np.floor(q.min(axis=0)).astype(int), np.ceil(q.max(axis=0)).astype(int)
    pair = np.concatenate([one.rgb[y0:y1, x0:x1], nine.rgb[y0:y1, x0:x1]], axis=1)
    return cv2.resize(pair, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)


def style_sheets(out: Path, n: int, args: dict[str, str], thumb: int = 160) -> Path:
    """One row per construction style (ground truth drawn): ``styles=real`` with each front
    style, handle kind, face frames and filled shelves made the only choice of its kind
    (``only``; the same ``n`` pieces in every row), then the whole mix; written as
    ``out/dataset_styles.jpg``."""
    from furniseg.data.generator import generate
    from furniseg.data.styles import CHOICES

    rows = []
    for only in (*[c for c in CHOICES if c != "none"], ""):
        params = GeneratorParams.from_strings({"n": str(n), "styles": "real", "only": only, **args})
        row = contact_sheet(list(generate(params)), cols=n, thumb=thumb)
        label = np.full((row.shape[0], 110, 3), 255, np.uint8)
        cv2.putText(label, only or "real mix", (6, row.shape[0] // 2 + 5),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)  # fmt: skip
        rows.append(np.concatenate([label, row], axis=1))
    path = out / "dataset_styles.jpg"
    save_rgb(path, np.concatenate(rows, axis=0))
    return path


def save_rgb(path: Path, img: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    flags = (
        [cv2.IMWRITE_JPEG_QUALITY, 82]
        if path.suffix == ".jpg"
        else [cv2.IMWRITE_PNG_COMPRESSION, 9]
    )
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR), flags)


def main(argv: list[str]) -> int:
    from furniseg.data.generator import generate

    args = dict(a.split("=", 1) for a in argv)
    out = Path(args.pop("out", "docs/images"))
    index = int(args.pop("triple", "26"))
    aa = args.pop("aa", None)
    if args.pop("sheets", "") == "styles":
        style_sheets(out, int(args.pop("n", "6")), args)
        return 0
    if aa is not None:
        params = GeneratorParams.from_strings({"n": str(int(aa) + 1), **args})
        save_rgb(out / "dataset_supersample.png", supersample_pair(params, int(aa)))
        return 0
    samples = list(generate(GeneratorParams.from_strings(args)))
    save_rgb(out / "dataset_contact_sheet.png", contact_sheet(samples))
    save_rgb(out / "dataset_triple.png", triple(samples[min(index, len(samples) - 1)]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
