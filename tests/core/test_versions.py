"""The library versions every run is tagged with and every model records."""

from __future__ import annotations

import platform

import cv2
import numpy as np
import scipy
import sklearn

from furniseg.app import versions as V


def test_library_versions_are_the_installed_ones():
    v = V.library_versions()
    assert v["python"] == platform.python_version()
    assert v["numpy"] == np.__version__ and v["scipy"] == scipy.__version__
    assert v["scikit-learn"] == sklearn.__version__
    # the distribution's version (5.1.0.95) carries the module's (5.1.0) and the build
    assert v["opencv"].startswith(cv2.__version__)
    assert {"hydra-core", "omegaconf", "mlflow"} <= set(v)
    tags = V.version_tags()
    assert {k: x for k, x in tags.items() if k.startswith("furniseg.lib.")} == {
        f"furniseg.lib.{k}": x for k, x in v.items()
    }
    assert {k for k in tags if not k.startswith("furniseg.lib.")} == {
        f"furniseg.machine.{k}" for k in V.machine()
    }


def test_machine_names_the_cpu_its_widest_vector_extension_and_the_c_library():
    """Runs on one pinned install differ by a point or two between machines, so runs are
    tagged with what decides the libraries' code paths (read from /proc/cpuinfo)."""
    info = (
        "processor\t: 0\nmodel name\t: Intel(R) Xeon(R)   Platinum 8375C CPU @ 2.90GHz\n"
        "flags\t\t: fpu sse4_2 avx avx2 fma avx512f avx512bw\n\n"
        "processor\t: 1\nmodel name\t: Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz\n"
        "flags\t\t: fpu sse4_2 avx avx2 fma avx512f avx512bw\n"
    )
    m = V.machine(info)
    assert m["cpu"] == "Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz"
    assert m["simd"] == "avx512f" and m["arch"] == platform.machine()
    amd = V.machine("model name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx avx2 fma\n")
    assert amd["cpu"] == "AMD EPYC" and amd["simd"] == "avx2"
    if platform.libc_ver()[0]:
        assert m["libc"].startswith(platform.libc_ver()[0])
    assert "simd" not in V.machine("")  # no /proc/cpuinfo: the CPU's name only, if known


def test_differences_name_changed_libraries_only():
    now = {"numpy": "2.4.6", "opencv": "5.1.0.95", "python": "3.11.7"}
    saved = {"numpy": "2.4.6", "opencv": "5.0.0.93", "furniseg": "0.1", "numba": "0.68.0"}
    assert V.differences(saved, now) == ["opencv 5.0.0.93 -> 5.1.0.95"]
    assert V.differences(now, now) == []
    assert V.differences({"opencv": "0.0.1"}) == [
        f"opencv 0.0.1 -> {V.library_versions()['opencv']}"
    ]


def test_constraints_pin_every_library_a_run_records():
    """constraints.txt (the README's reproduction install) pins each recorded library."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "constraints.txt").read_text()
    pins = dict(ln.split("==", 1) for ln in text.splitlines() if ln and not ln.startswith("#"))
    assert all("==" not in v and v.strip() for v in pins.values())
    for name, dists in V.LIBRARIES:
        assert any(d in pins for d in dists), name
