"""The library versions every run is tagged with and every model records."""

from __future__ import annotations

import platform

import cv2
import numpy as np
import scipy
import sklearn

from furniseg.core import versions as V


def test_library_versions_are_the_installed_ones():
    v = V.library_versions()
    assert v["python"] == platform.python_version()
    assert v["numpy"] == np.__version__ and v["scipy"] == scipy.__version__
    assert v["scikit-learn"] == sklearn.__version__
    # the distribution's version (5.1.0.95) carries the module's (5.1.0) and the build
    assert v["opencv"].startswith(cv2.__version__)
    assert {"hydra-core", "omegaconf", "mlflow"} <= set(v)
    tags = V.version_tags()
    assert tags == {f"furniseg.lib.{k}": x for k, x in v.items()}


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
