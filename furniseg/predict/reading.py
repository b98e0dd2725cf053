"""Validated reading of user images and depth maps: every problem is one InputError line
naming the file and what is wrong (docs/reference.md: exit codes and bad input).

Policy (documented in the README):

* images: PNG, JPEG, BMP, TIFF, WebP; grey, grey+alpha, RGBA and 16-bit images are
  accepted and converted to 8-bit RGB (alpha dropped); EXIF orientation is applied.
  At least :data:`MIN_SIDE` px on each side; at most ``max_pixels`` (default
  :data:`MAX_PIXELS`, 100 MP, checked from the file header before decoding). Images larger
  than :data:`WORK_MAX_SIDE` px are segmented on a downscaled copy (the front is
  segmented at 500 px anyway) and the results mapped back to the original pixels.
* depth: one channel, same size as the image. 16-bit (or 32-bit) integers are units of
  ``depth_scale`` per metre (default 1000 = mm); float files (``.npy``, float TIFF, EXR
  where the OpenCV build reads it) are metres. ``0`` = no reading. NaN/inf are refused
  unless ``depth_nan=zero`` (then they become 0 = no reading); negative values, all-zero
  maps, float maps in millimetres and 8-bit maps are refused.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import cv2
import numpy as np

from furniseg.core.errors import InputError

IMAGE_EXTS: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
DEPTH_EXTS: tuple[str, ...] = (".png", ".tif", ".tiff", ".npy", ".exr")
MIN_SIDE = 32
MAX_PIXELS = 100_000_000
WORK_MAX_SIDE = 2000
FLOAT_DEPTH_MAX_M = 50.0  # a float map whose typical value is above this is not in metres


def _read_bytes(path: Path) -> bytes:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    if not data:
        raise InputError(f"{path}: the file is empty")
    return data


def header_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG or JPEG header without decoding the pixels."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        w, h = struct.unpack(">II", data[16:24])
        return int(w), int(h)
    if data[:2] == b"\xff\xd8":
        i = 2
        while i + 9 < len(data):
            if data[i] != 0xFF:
                i += 1
                continue
            marker = data[i + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7 or marker == 0xFF:
                i += 1 if marker == 0xFF else 2
                continue
            seg = struct.unpack(">H", data[i + 2 : i + 4])[0]
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
                h, w = struct.unpack(">HH", data[i + 5 : i + 9])
                return int(w), int(h)
            i += 2 + seg
    return None


def _truncated(data: bytes) -> bool:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return data.rfind(b"IEND") < 0
    if data[:2] == b"\xff\xd8":
        # in entropy-coded data every 0xFF is stuffed, so after the last start-of-scan the
        # end-of-image marker must follow (an EXIF thumbnail's EOI comes before it)
        sos, eoi = data.rfind(b"\xff\xda"), data.rfind(b"\xff\xd9")
        return sos < 0 or eoi < sos
    return False


def read_image(
    path: str | os.PathLike[str], max_pixels: int = MAX_PIXELS, exif: bool = True
) -> np.ndarray:
    """(H, W, 3) uint8 RGB, or InputError naming the file and the problem.

    ``exif``: turn the picture as its EXIF orientation says (what a viewer shows, so a
    front quad picked in a viewer fits); datasets are read without it, as ``data=coco``
    reads them, because their annotations refer to the stored pixels."""
    path = Path(path)
    data = _read_bytes(path)
    size = header_size(data)
    if size is not None:
        _check_size(path, *size, max_pixels)
    if _truncated(data):
        raise InputError(f"{path}: the image file is truncated (incomplete download or copy?)")
    flags = (
        cv2.IMREAD_ANYCOLOR | cv2.IMREAD_ANYDEPTH | (0 if exif else cv2.IMREAD_IGNORE_ORIENTATION)
    )
    img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    if img is None or img.size == 0:
        raise InputError(
            f"{path}: not a readable image (corrupt, or not one of {', '.join(IMAGE_EXTS)})"
        )
    if img.dtype == np.uint16:  # as data=coco reads 16-bit pictures
        img = (img >> 8).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise InputError(f"{path}: pixels of type {img.dtype}; expected an 8- or 16-bit picture")
    _check_size(path, img.shape[1], img.shape[0], max_pixels)
    if img.ndim == 2 or img.shape[2] == 1:
        return cv2.cvtColor(img.reshape(img.shape[:2]), cv2.COLOR_GRAY2RGB)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    return np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))


def _check_size(path: Path, w: int, h: int, max_pixels: int) -> None:
    if w < MIN_SIDE or h < MIN_SIDE:
        raise InputError(
            f"{path}: the image is {w}x{h} px; furniseg needs at least {MIN_SIDE} px on each side"
        )
    if w * h > max_pixels:
        raise InputError(
            f"{path}: the image is {w}x{h} px ({w * h / 1e6:.0f} MP), above the "
            f"{max_pixels / 1e6:g} MP limit; downscale it or raise max_mp="
        )


def read_depth(
    path: str | os.PathLike[str],
    shape: tuple[int, int],
    depth_scale: float = 1000.0,
    nan: str = "error",
) -> np.ndarray:
    """(H, W) float32 metres, 0 = no reading; InputError naming the file otherwise."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".npy":
        try:
            raw = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise InputError(f"{path}: not a readable .npy array ({exc})") from exc
    else:
        data = _read_bytes(path)
        if _truncated(data):
            raise InputError(f"{path}: the depth file is truncated")
        if ext == ".exr":
            os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
        try:
            raw = cv2.imdecode(
                np.frombuffer(data, np.uint8), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_UNCHANGED
            )
        except cv2.error as exc:
            raise InputError(
                f"{path}: cannot decode the depth file ({str(exc).strip().splitlines()[-1]})"
            ) from exc
        if raw is None and ext == ".exr":
            raise InputError(
                f"{path}: this OpenCV build cannot read EXR; save float metres as .npy or float TIFF"
            )
        if raw is None:
            raise InputError(
                f"{path}: not a readable depth file (use a 16-bit PNG in mm, or float metres in .npy)"
            )
    raw = np.asarray(raw)
    if raw.ndim == 3 and raw.shape[2] == 1:
        raw = raw[:, :, 0]
    if raw.ndim != 2:
        raise InputError(f"{path}: depth has shape {raw.shape}; expected one channel (H, W)")
    h, w = shape
    if raw.shape != (h, w):
        raise InputError(
            f"{path}: depth is {raw.shape[1]}x{raw.shape[0]} px, the image is {w}x{h} px"
        )
    return _to_metres(path, raw, depth_scale, nan)


def _to_metres(path: Path, raw: np.ndarray, depth_scale: float, nan: str) -> np.ndarray:
    if raw.dtype == np.uint8 or raw.dtype == bool:
        raise InputError(
            f"{path}: 8-bit depth has no metric range; save 16-bit PNG (mm) or float metres (.npy)"
        )
    if np.issubdtype(raw.dtype, np.integer):
        if raw.min() < 0:
            raise InputError(f"{path}: depth has negative values (min {raw.min()})")
        depth = raw.astype(np.float32) / np.float32(depth_scale)  # bit-identical to data=coco
    elif np.issubdtype(raw.dtype, np.floating):
        depth = raw.astype(np.float32)
        bad = ~np.isfinite(depth)
        if bad.any():
            if nan != "zero":
                raise InputError(
                    f"{path}: depth has {int(bad.sum())} NaN/inf values; furniseg uses 0 for 'no reading' "
                    "(replace them, or pass depth_nan=zero)"
                )
            depth[bad] = 0.0
        if (depth < 0).any():
            raise InputError(f"{path}: depth has negative values (min {float(depth.min()):.3g})")
        valid = depth[depth > 0]
        if valid.size and float(np.median(valid)) > FLOAT_DEPTH_MAX_M:
            raise InputError(
                f"{path}: float depth with median {float(np.median(valid)):.0f} is not in metres "
                "(float depth files must be metres; integer files are scaled by depth_scale)"
            )
    else:
        raise InputError(f"{path}: depth of dtype {raw.dtype} is not supported (uint16 or float)")
    if not (depth > 0).any():
        raise InputError(f"{path}: every depth value is 0 (no reading anywhere)")
    return depth


def parse_quad(text: str, where: str = "front") -> np.ndarray:
    """``x1,y1,...,x4,y4`` (TL TR BR BL) -> (4, 2) float array."""
    try:
        vals = [float(v) for v in str(text).replace(";", ",").split(",") if v.strip()]
    except ValueError as exc:
        raise InputError(
            f"{where}={text}: expected 8 numbers x1,y1,x2,y2,x3,y3,x4,y4 (TL TR BR BL)"
        ) from exc
    if len(vals) != 8 or not np.all(np.isfinite(vals)):
        raise InputError(
            f"{where}={text}: expected 8 finite numbers x1,y1,...,x4,y4 (TL TR BR BL), got {len(vals)}"
        )
    return np.asarray(vals, dtype=np.float64).reshape(4, 2)
