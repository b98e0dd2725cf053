"""Fixtures of the predict tests: small fitted models saved as real model folders, and a
helper that runs ``furniseg.predict``'s own ``main`` in-process (exit code, stdout, stderr)."""

from __future__ import annotations

from pathlib import Path

import pytest
from furniseg_toy import tiny as T

from furniseg.app.model import save_model

REAL_OVERRIDES = [
    "+energy=full",
    "optimizer.steps_per_temp=30",
    "optimizer.alpha=0.8",
    "front.long_side=250",
    # fast, deterministic plugins for the many short runs; the slow round trip in
    # test_cli.py trains the configured defaults
    "edges=canny",
    "weighting=shape_only",
    "n_jobs=1",
]


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory) -> Path:
    return save_model(T.fitted(use_depth=False), tmp_path_factory.mktemp("tiny") / "model")


@pytest.fixture(scope="session")
def tiny_depth_model(tmp_path_factory) -> Path:
    return save_model(T.fitted(use_depth=True), tmp_path_factory.mktemp("tinyd") / "model")


@pytest.fixture(scope="session")
def real_model(tmp_path_factory) -> Path:
    """The configured real plugins with a short annealing schedule, for subprocess runs
    (a child process only knows the plugins shipped with furniseg)."""
    from furniseg.app.config import compose
    from furniseg.core.pipeline import Pipeline

    pipe = Pipeline(compose(REAL_OVERRIDES)).fit([T.furniture(i, 240, 320) for i in range(12)])
    return save_model(pipe, tmp_path_factory.mktemp("real") / "model")


@pytest.fixture()
def predict(capsys):
    """Run ``python -m furniseg.predict KEY=VALUE ...`` in-process: (code, stdout, stderr)."""
    from furniseg.predict import main

    def run(**kw):
        argv = [f"{k}={v}" for k, v in kw.items()]
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run
