"""A worker process killed while its pool starts, or mid-job, ends the run with exit 1 and
one line naming the cause, in bounded time: the MLflow run FAILED, the finished images
kept. For every pool a run starts: the folds side by side, the training's joblib workers,
and predict's n_jobs (tests/predict/test_cli.py)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from procs import LOKY, SPAWNED, ended_failed, kill_a_worker, start

from furniseg.app.tracking import client

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("when", ["start", "mid"])
def test_a_fold_worker_killed_fails_the_run(tmp_path: Path, quick_overrides, when: str) -> None:
    args = [a for a in quick_overrides if a != "n_jobs=1"] + ["n_jobs=2"]  # folds side by side
    proc = start(["+energy=full", *args], tmp_path)
    t0 = time.time()
    ready = (tmp_path, "runs/outputs/*/parts/fold*.jsonl")
    victim = kill_a_worker(proc, SPAWNED, when, ready if when == "mid" else None)
    line = ended_failed(proc, t0)
    assert f"pid {victim}, killed by SIGKILL" in line and "of 2 in hand" in line, line
    cl = client(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    (run,) = cl.search_runs([cl.get_experiment_by_name("furniseg").experiment_id])
    assert run.info.status == "FAILED"
    assert f"run {run.info.run_id} FAILED" in line
    out = tmp_path / "runs" / "outputs" / run.info.run_id
    assert not (out / "parts").exists()
    kept = (out / "predictions.jsonl").read_text().splitlines()
    if when == "mid":  # the images the killed fold had finished are merged in
        assert len(kept) >= 1
    assert len({(json.loads(x)["fold"], json.loads(x)["image_id"]) for x in kept}) == len(kept)


def test_a_training_worker_killed_at_start_fails_the_run(tmp_path: Path, quick_overrides) -> None:
    """One fold at a time on two cores: the objectness stage runs the proposal stages on its
    training fronts in joblib's worker processes."""
    args = [a for a in quick_overrides if a not in ("n_jobs=1", "objectness=none")]
    args += ["objectness=learned", "n_jobs=2", "protocol.parallel_folds=false"]
    proc = start(["+energy=full", *args], tmp_path)
    t0 = time.time()
    kill_a_worker(proc, LOKY, "start")
    line = ended_failed(proc, t0)
    assert "SIGKILL" in line, line
    cl = client(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    (run,) = cl.search_runs([cl.get_experiment_by_name("furniseg").experiment_id])
    assert run.info.status == "FAILED"
