"""The versions of the numerical libraries a result depends on.

A run's figures depend on more than furniseg's code: the pipeline thresholds continuous
values (candidate edge pixels, forest and boosting splits, line scores, the sampler's
acceptances), so a rounding difference of one unit in the last place in a library's filter
can change a decision and everything after it. Measured (docs/results.md, "Reproducibility"):
opencv-python-headless 5.0.0 -> 5.1.0 changes float32 ``cv2.Sobel`` by at most 4.8e-7 (the
last columns of a row, a SIMD tail), the HSV conversion and ``warpPerspective`` by at most
5e-5 (``benchmarks/lib_rounding.py``), and moves the main job's F1 by 0.8 points. So every
MLflow run is tagged with these versions (``furniseg.lib.<name>``) and every saved model
records them in ``model.json``: two runs are comparable to the digit only when their tags
agree. The machine matters too: the same pinned install gave F1 87.1 / combined 79.5 on one
machine and 85.5 / 77.7 on an AVX2-only AMD EPYC (docs/results.md), as libraries pick their SIMD
code paths (and the C library its maths) at run time. So runs are also tagged with the CPU
model, its widest vector extension and the C library (``furniseg.machine.<name>``).
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

# (tag name, distributions that provide it, first found wins)
LIBRARIES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("numpy", ("numpy",)),
    ("scipy", ("scipy",)),
    ("scikit-learn", ("scikit-learn",)),
    (
        "opencv",
        (
            "opencv-python-headless",
            "opencv-python",
            "opencv-contrib-python-headless",
            "opencv-contrib-python",
        ),
    ),
    ("numba", ("numba",)),
    ("hydra-core", ("hydra-core",)),
    ("omegaconf", ("omegaconf",)),
    ("mlflow", ("mlflow", "mlflow-skinny")),
)
TAG_PREFIX = "furniseg.lib."
MACHINE_PREFIX = "furniseg.machine."
# widest first: the first the CPU has is the one vectorised library code paths use
SIMD = ("avx512f", "avx2", "avx", "sse4_2", "neon", "asimd")


def library_versions() -> dict[str, str]:
    """``{"python": "3.11.2", "numpy": "2.4.6", "opencv": "5.1.0.95", ...}``; a library that
    is not installed is left out (numba is optional)."""
    out = {"python": platform.python_version()}
    for name, dists in LIBRARIES:
        for dist in dists:
            try:
                out[name] = metadata.version(dist)
                break
            except metadata.PackageNotFoundError:
                continue
    return out


def machine(cpuinfo: str | None = None) -> dict[str, str]:
    """``{"cpu": "AMD EPYC", "simd": "avx2", "libc": "glibc 2.36", "arch": "x86_64"}``: what
    besides the libraries decides their rounding. ``cpuinfo`` is /proc/cpuinfo's text (read
    when None; elsewhere ``platform.processor()`` names the CPU and ``simd`` is left out)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text(errors="replace")
        except OSError:
            cpuinfo = ""
    out = {"arch": platform.machine() or "?"}
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, sep, val = line.partition(":")
        if sep and key.strip() not in fields:
            fields[key.strip()] = val.strip()
    name = fields.get("model name") or fields.get("Model") or platform.processor()
    if name:
        out["cpu"] = " ".join(name.split())[:100]
    flags = set((fields.get("flags") or fields.get("Features") or "").split())
    simd = next((f for f in SIMD if f in flags), None)
    if simd:
        out["simd"] = simd
    libc, ver = platform.libc_ver()
    if libc:
        out["libc"] = f"{libc} {ver}"
    return out


def version_tags() -> dict[str, str]:
    """:func:`library_versions` and :func:`machine` as MLflow tags (``furniseg.lib.numpy``,
    ``furniseg.machine.cpu`` ...)."""
    return {TAG_PREFIX + k: v for k, v in library_versions().items()} | {
        MACHINE_PREFIX + k: v for k, v in machine().items()
    }


def differences(saved: dict[str, str], current: dict[str, str] | None = None) -> list[str]:
    """``"opencv 5.0.0.93 -> 5.1.0.95"`` for every library whose saved version differs from
    the installed one (libraries missing on either side are skipped)."""
    now = library_versions() if current is None else current
    return [
        f"{k} {saved[k]} -> {now[k]}"
        for k in sorted(saved)
        if k in now and k != "furniseg" and str(saved[k]) != now[k]
    ]
