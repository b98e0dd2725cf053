"""Shared test set-up: MLflow telemetry off, and a tiny dataset written once per session."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# the toy plugin package (tests/toy_plugin/furniseg_toy): tiny plugins of every kind and small
# fronts for the tests; its entry points register only where it is installed
sys.path.insert(0, str(Path(__file__).resolve().parent / "toy_plugin"))

# Before anything imports mlflow: no telemetry, no usage pings, no git prompts.
os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"
os.environ["DO_NOT_TRACK"] = "true"
os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Eight synthetic RGB-D images in the dataset layout (read with
    ``data=coco data.root=<this path>``), made by the datagen once per session."""
    from furniseg.data.cache import generate_to
    from furniseg.data.params import GeneratorParams

    out = tmp_path_factory.mktemp("data") / "small"
    return generate_to(out, GeneratorParams(n=8, seed=0), progress=False)


@pytest.fixture(scope="session")
def furniseg_cli():
    """Run ``python -m <module> ARGS`` in a folder, as a user would (a real subprocess,
    telemetry off); returns the CompletedProcess. ``module`` defaults to ``furniseg``."""
    import subprocess
    import sys

    def run(
        args: list[str],
        cwd: Path,
        timeout: float = 600,
        module: str = "furniseg",
        env: dict[str, str] | None = None,
    ) -> subprocess.CompletedProcess:
        # a tracking URI of the caller's shell must not redirect the test's runs
        full_env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
        full_env.update(
            MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", PYTHONWARNINGS="ignore"
        )
        full_env.update(env or {})
        return subprocess.run(
            [sys.executable, "-m", module, *args],
            cwd=cwd,
            env=full_env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    return run


@pytest.fixture(scope="session")
def quick_overrides(small_dataset: Path) -> list[str]:
    """Overrides for a run of a few seconds on ``small_dataset``: 2 folds, the cheapest
    stages (no training of an edge forest, codebook, objectness or robot stages, no
    augmentation), a short annealing schedule, two overlay pictures per fold. For tests of
    the machinery, not of the method (the learned stages train in about twice the rest)."""
    return [
        "data=coco",
        f"data.root={small_dataset}",
        "protocol.folds=2",
        "edges=canny",
        "weighting=shape_only",
        "objectness=none",
        "handles=none",
        "articulation=none",
        "augment=none",
        "optimizer.T_min=0.1",
        "optimizer.alpha=0.5",
        "optimizer.steps_per_temp=100",
        "artifacts.overlays=2",
        "n_jobs=1",  # worker processes cost more than they save on runs this small
    ]
