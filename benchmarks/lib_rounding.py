"""Do two installs compute the same? The OpenCV filters furniseg uses, on fixed inputs.

    python benchmarks/lib_rounding.py dump A.npz      # in one environment
    python benchmarks/lib_rounding.py dump B.npz      # in another (other opencv, numpy ...)
    python benchmarks/lib_rounding.py diff A.npz B.npz

``dump`` runs every OpenCV call the pipeline makes (colour conversions, Sobel, Gaussian and
box filters, resizes, warps, morphology, Canny, JPEG) with the pipeline's arguments on
seeded random images and saves the outputs with the library versions; ``diff`` prints, per
operation, the largest absolute difference between the two files. A difference of 1e-7 is
enough to move a run: the pipeline thresholds these values (candidate edge pixels, tree
splits), so one decision changes and the rest follows (docs/results.md, "Reproducibility":
opencv 5.0.0 -> 5.1.0 differs only in float32 Sobel (a row's last columns), HSV and
warpPerspective, by <= 5e-5, and moved the main job's F1 by 0.8).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import cv2
import numpy as np

sys.path.insert(0, ".")
from furniseg.app.versions import library_versions  # noqa: E402


def operations() -> dict[str, Callable[[], np.ndarray]]:
    rng = np.random.default_rng(0)
    f = rng.random((240, 333), dtype=np.float32)
    f3 = rng.random((240, 333, 3), dtype=np.float32)
    u = (rng.random((240, 333)) * 255).astype(np.uint8)
    u3 = (rng.random((240, 333, 3)) * 255).astype(np.uint8)
    k = np.ones((3, 7), np.uint8)
    H = np.array([[1.1, 0.05, 3], [0.02, 0.95, 2], [1e-4, 2e-4, 1]])
    return {
        "cvtColor RGB2LAB uint8": lambda: cv2.cvtColor(u3, cv2.COLOR_RGB2LAB),
        "cvtColor RGB2LAB float32": lambda: cv2.cvtColor(f3, cv2.COLOR_RGB2LAB),
        "cvtColor RGB2HSV float32": lambda: cv2.cvtColor(f3, cv2.COLOR_RGB2HSV),
        "cvtColor RGB2HSV uint8": lambda: cv2.cvtColor(u3, cv2.COLOR_RGB2HSV),
        "cvtColor RGB2GRAY float32": lambda: cv2.cvtColor(f3, cv2.COLOR_RGB2GRAY),
        "Sobel dx float32": lambda: cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3),
        "Sobel dxx float32": lambda: cv2.Sobel(f, cv2.CV_32F, 2, 0, ksize=3),
        "Sobel dy reflect": lambda: cv2.Sobel(
            f, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REFLECT
        ),
        "GaussianBlur sigma 1": lambda: cv2.GaussianBlur(f, (0, 0), 1.0),
        "GaussianBlur sigma 2.3": lambda: cv2.GaussianBlur(f, (0, 0), 2.3),
        "GaussianBlur RGB": lambda: cv2.GaussianBlur(f3, (0, 0), 1.5),
        "GaussianBlur 5x5": lambda: cv2.GaussianBlur(f, (5, 5), 1.2),
        "GaussianBlur reflect": lambda: cv2.GaussianBlur(
            f, (0, 0), 1.7, borderType=cv2.BORDER_REFLECT
        ),
        "resize AREA down": lambda: cv2.resize(f, (200, 144), interpolation=cv2.INTER_AREA),
        "resize AREA up": lambda: cv2.resize(f, (500, 360), interpolation=cv2.INTER_AREA),
        "resize LINEAR up": lambda: cv2.resize(f, (500, 360), interpolation=cv2.INTER_LINEAR),
        "resize LINEAR RGB": lambda: cv2.resize(f3, (500, 360), interpolation=cv2.INTER_LINEAR),
        "resize CUBIC": lambda: cv2.resize(f[:20, :20], (64, 64), interpolation=cv2.INTER_CUBIC),
        "resize NEAREST": lambda: cv2.resize(f, (500, 360), interpolation=cv2.INTER_NEAREST),
        "warpPerspective RGB": lambda: cv2.warpPerspective(f3, H, (500, 360)),
        "warpPerspective NEAREST": lambda: cv2.warpPerspective(
            f, H, (500, 360), flags=cv2.INTER_NEAREST
        ),
        "morphology OPEN": lambda: cv2.morphologyEx(f, cv2.MORPH_OPEN, k),
        "morphology CLOSE const": lambda: cv2.morphologyEx(
            u, cv2.MORPH_CLOSE, k, borderType=cv2.BORDER_CONSTANT, borderValue=0
        ),
        "morphology TOPHAT": lambda: cv2.morphologyEx(f, cv2.MORPH_TOPHAT, k),
        "morphology BLACKHAT": lambda: cv2.morphologyEx(f, cv2.MORPH_BLACKHAT, k),
        "dilate": lambda: cv2.dilate(f, k),
        "erode": lambda: cv2.erode(f, k),
        "boxFilter": lambda: cv2.boxFilter(f, -1, (5, 5), normalize=False),
        "blur reflect": lambda: cv2.blur(f, (7, 3), borderType=cv2.BORDER_REFLECT),
        "medianBlur": lambda: cv2.medianBlur(u, 5),
        "Canny L2": lambda: cv2.Canny(u, 50, 150, L2gradient=True),
        "JPEG q80 round trip": lambda: cv2.imdecode(
            cv2.imencode(".jpg", u3, [cv2.IMWRITE_JPEG_QUALITY, 80])[1], cv2.IMREAD_COLOR
        ),
    }


def dump(path: str) -> None:
    out = {name: np.asarray(fn()) for name, fn in operations().items()}
    np.savez_compressed(path, versions=json.dumps(library_versions()), **out)
    print(f"{len(out)} operations with opencv {cv2.__version__} -> {path}")


def diff(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    va, vb = json.loads(str(a["versions"])), json.loads(str(b["versions"]))
    print(f"A: {a_path} {va}\nB: {b_path} {vb}")
    n_diff = 0
    for name in sorted(set(a.files) - {"versions"}):
        if name not in b.files:
            print(f"{name:28s} only in A")
            continue
        x, y = a[name].astype(np.float64), b[name].astype(np.float64)
        if x.shape != y.shape:
            print(f"{name:28s} shapes {x.shape} vs {y.shape}")
            n_diff += 1
            continue
        d = float(np.abs(x - y).max())
        n_diff += d > 0
        share = float(np.mean(x != y))
        print(f"{name:28s} max |A - B| {d:.3g}" + (f"  ({share:.1%} of values)" if d else ""))
    print(f"{n_diff} of {len(a.files) - 1} operations differ")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "dump":
        dump(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "diff":
        sys.exit(diff(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
