"""MLflow tracking: one run per experiment, nested under a sweep's parent run.

Uses ``MlflowClient`` (no fluent global state), so several runs can live in one process
(Hydra's basic launcher runs sweep jobs in the launching process). Metrics go out in
batches. A run always ends FINISHED, FAILED or KILLED; what was logged stays.
"""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from furniseg import __version__

PARENT_ENV = "FURNISEG_PARENT_RUN_ID"
PARENT_FILE = "mlflow_parent_run_id"
_MAX_PARAM = 500
_BATCH = 900  # MLflow accepts at most 1000 metrics per batch


def quiet_mlflow() -> None:
    """Telemetry off and no interactive prompts (tests and CI)."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    os.environ.setdefault("DO_NOT_TRACK", "true")
    os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")


def tracking_uri(uri: str | None) -> str:
    if uri:
        return str(uri)
    runs = Path.cwd() / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{runs / 'mlflow.db'}"


def artifact_root() -> str:
    return (Path.cwd() / "runs" / "artifacts").as_uri()


def client(uri: str | None):
    quiet_mlflow()
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=tracking_uri(uri))


def ensure_experiment(cl, name: str) -> str:
    """Get or create the experiment; safe when several processes race to create it."""
    from mlflow.exceptions import MlflowException

    exp = cl.get_experiment_by_name(name)
    if exp is not None:
        if exp.lifecycle_stage == "deleted":
            cl.restore_experiment(exp.experiment_id)
        return exp.experiment_id
    is_local = cl.tracking_uri.startswith("sqlite:") or cl.tracking_uri.startswith("file:")
    try:
        return cl.create_experiment(name, artifact_location=artifact_root() if is_local else None)
    except MlflowException:
        exp = cl.get_experiment_by_name(name)
        if exp is None:
            raise
        return exp.experiment_id


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            s = json.dumps(v) if isinstance(v, list | tuple) else str(v)
            out[key] = s[:_MAX_PARAM]
    return out


def git_commit() -> str:
    here = Path(__file__).resolve().parent
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=5, check=True).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


class Run:
    """A live MLflow run, logged through the client."""

    def __init__(self, uri: str | None, experiment: str, name: str | None = None,
                 tags: Mapping[str, str] | None = None, parent_id: str | None = None) -> None:
        self.client = client(uri)
        self.experiment_id = ensure_experiment(self.client, experiment)
        all_tags = {"furniseg.version": __version__, "mlflow.source.git.commit": git_commit()}
        if name:
            all_tags["mlflow.runName"] = name
        if parent_id:
            all_tags["mlflow.parentRunId"] = parent_id
        all_tags.update(tags or {})
        self.run = self.client.create_run(self.experiment_id, tags=all_tags)
        self.id: str = self.run.info.run_id
        self.status: str | None = None

    def log_params(self, params: Mapping[str, str]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v) for k, v in params.items()]
        for i in range(0, len(items), 100):
            self.client.log_batch(self.id, params=items[i:i + 100])

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0, prefix: str = "") -> None:
        import time

        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [Metric(prefix + k, float(v), ts, step) for k, v in metrics.items()]
        for i in range(0, len(items), _BATCH):
            self.client.log_batch(self.id, metrics=items[i:i + _BATCH])

    def set_tags(self, tags: Mapping[str, str]) -> None:
        from mlflow.entities import RunTag

        self.client.log_batch(self.id, tags=[RunTag(k, str(v)) for k, v in tags.items()])

    def log_artifacts(self, local_dir: str | Path, artifact_path: str | None = None) -> None:
        if Path(local_dir).exists() and any(Path(local_dir).iterdir()):
            self.client.log_artifacts(self.id, str(local_dir), artifact_path)

    def end(self, status: str = "FINISHED") -> None:
        if self.status is None:
            self.status = status
            self.client.set_terminated(self.id, status)


def sweep_parent_id() -> str | None:
    """The parent run of the current Hydra sweep job, if any."""
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        hc = HydraConfig.get()
        if hc.mode != RunMode.MULTIRUN:
            return None
        f = Path(hc.sweep.dir) / PARENT_FILE
        if f.exists():
            return f.read_text().strip()
    except (ValueError, ImportError):
        pass
    return os.environ.get(PARENT_ENV)


def hydra_overrides() -> list[str]:
    try:
        from hydra.core.hydra_config import HydraConfig

        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []
