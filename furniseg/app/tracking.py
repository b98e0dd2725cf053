"""MLflow tracking: one run per experiment, nested under a sweep's parent run.

Uses ``MlflowClient`` (no fluent global state), so several runs can live in one process
(Hydra's basic launcher runs sweep jobs in the launching process). Metrics go out in
batches. A run always ends FINISHED, FAILED or KILLED; what was logged stays.

Several sweep jobs may write to one local sqlite file at once. SQLite serialises writers
and answers ``database is locked`` when a transaction cannot get the write lock (at once,
when upgrading a read to a write, to avoid a deadlock); every store call is therefore
retried with jittered exponential backoff, and run creation is made idempotent with a
per-attempt tag so that a retry after an ambiguous failure never makes a second run.
"""

from __future__ import annotations

import json
import logging
import os
import random
import subprocess
import time
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from furniseg import __version__
from furniseg.app.versions import version_tags

PARENT_ENV = "FURNISEG_PARENT_RUN_ID"
PARENT_FILE = "mlflow_parent_run_id"
UID_TAG = "furniseg.run_uid"
_MAX_PARAM = 500
_BATCH = 900  # MLflow accepts at most 1000 metrics per batch
_RETRIES = 12  # ~0.05 * 2**k capped at 4 s: about 30 s of waiting in the worst case
_LOCK_WORDS = (
    "database is locked",
    "database table is locked",
    "database schema has changed",
    "unable to open database file",
    "disk i/o error",
)

T = TypeVar("T")
log = logging.getLogger("furniseg.tracking")
retries_done = 0  # transient store errors retried in this process (read by the race test)

#: the tag of a sweep's parent run (its children carry ``mlflow.parentRunId``)
SWEEP_TAG = "furniseg.sweep"


#: loggers whose INFO lines only narrate a store's set-up ("Creating initial MLflow database
#: tables...", the schema migrations): kept at WARNING unless the user set their level
_SETUP_LOGGERS = ("mlflow.store.db.utils", "alembic.runtime.migration")


def quiet_mlflow() -> None:
    """Telemetry off, no interactive prompts (tests and CI), no progress bar per artifact
    downloaded (furniseg.compare reads one per run) and no narration of a new store's
    set-up on the terminal (its warnings and errors still show)."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    os.environ.setdefault("DO_NOT_TRACK", "true")
    os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
    for name in _SETUP_LOGGERS:
        logger = logging.getLogger(name)
        if logger.level == logging.NOTSET:
            logger.setLevel(logging.WARNING)


def tracking_uri(uri: str | None) -> str:
    """``uri`` if given, else ``MLFLOW_TRACKING_URI``, else ``sqlite:///<cwd>/runs/mlflow.db``."""
    if uri:
        return str(uri)
    if os.environ.get("MLFLOW_TRACKING_URI"):
        return os.environ["MLFLOW_TRACKING_URI"]
    runs = Path.cwd() / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{runs / 'mlflow.db'}"


def artifact_root(uri: str) -> str | None:
    """Where a new experiment keeps its artifacts: ``artifacts/`` beside a sqlite file
    (``<cwd>/runs/artifacts`` for the default store), ``<cwd>/runs/artifacts`` for another
    database; the server's (or MLflow's) own choice for a tracking server or a file store."""
    if uri.startswith("sqlite:///"):
        return (Path(uri[len("sqlite:///") :]).parent / "artifacts").resolve().as_uri()
    if uri.startswith(("http:", "https:", "file:", "databricks")) or "://" not in uri:
        return None
    return (Path.cwd() / "runs" / "artifacts").as_uri()


def local_artifact_dir(artifact_uri: str | None) -> Path | None:
    """A run's artifact folder when it is on this machine's file system (a file store, or
    a database whose artifact root is a local folder, as by default); None when a server
    or a cloud store keeps the artifacts."""
    from mlflow.utils.file_utils import local_file_uri_to_path
    from mlflow.utils.uri import is_local_uri

    if not artifact_uri or not is_local_uri(artifact_uri):
        return None
    return Path(local_file_uri_to_path(artifact_uri))


def link_artifacts(artifact_uri: str | None, link: Path, artifact_path: str | None = None) -> bool:
    """Make ``link`` a symbolic link to the run's local artifact folder (``artifact_path``
    inside it), so that what is written under ``link`` is stored once, as the run's
    artifacts, as it is written, and needs no copying. True when ``link`` is (already) that
    link; False, and nothing changed, when the artifacts are not on this machine, ``link``
    is something else, or the file system makes no links: the caller writes a plain folder
    and logs it at the end."""
    art = local_artifact_dir(artifact_uri)
    if art is None:
        return False
    target = (art / artifact_path) if artifact_path else art
    if link.is_symlink():
        return link.resolve() == target.resolve()
    if link.exists():
        return False
    try:
        target.mkdir(parents=True, exist_ok=True)
        link.parent.mkdir(parents=True, exist_ok=True)
        try:
            rel = os.path.relpath(target, link.parent)  # still good when runs/ is moved whole
        except ValueError:  # another drive (Windows)
            rel = str(target)
        link.symlink_to(rel, target_is_directory=True)
    except OSError as exc:
        log.info("artifacts of %s copied at the end (no link: %s)", link, exc)
        return False
    return True


def is_transient(exc: BaseException) -> bool:
    """A lock or busy error of a concurrent sqlite writer (worth retrying)."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if any(w in str(e).lower() for w in _LOCK_WORDS):
            return True
        e = e.__cause__ or e.__context__
    return False


def _backoff(attempt: int, exc: BaseException) -> None:
    global retries_done
    retries_done += 1
    wait = min(4.0, 0.05 * 2**attempt) * (0.5 + random.random())
    log.info(
        "tracking store busy (%s); retry %d in %.2f s",
        str(exc).splitlines()[0][:120],
        attempt + 1,
        wait,
    )
    time.sleep(wait)


def retrying(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Call ``fn``, retrying transient store errors with jittered exponential backoff."""
    for attempt in range(_RETRIES):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:
            if attempt == _RETRIES - 1 or not is_transient(exc):
                raise
            _backoff(attempt, exc)
    raise AssertionError("unreachable")


def client(uri: str | None):
    """An ``MlflowClient``; opening a fresh sqlite store creates its tables, so it is retried."""
    quiet_mlflow()
    from mlflow.tracking import MlflowClient

    return retrying(MlflowClient, tracking_uri=tracking_uri(uri))


def ensure_experiment(cl, name: str) -> str:
    """Get or create the experiment; safe when several processes race to create it."""
    from mlflow.exceptions import MlflowException

    exp = retrying(cl.get_experiment_by_name, name)
    if exp is not None:
        if exp.lifecycle_stage == "deleted":
            retrying(cl.restore_experiment, exp.experiment_id)
        return exp.experiment_id
    try:
        return retrying(
            cl.create_experiment, name, artifact_location=artifact_root(cl.tracking_uri)
        )
    except MlflowException:
        exp = retrying(cl.get_experiment_by_name, name)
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
        return (
            subprocess.run(
                ["git", "rev-parse", "HEAD"],
                cwd=here,
                capture_output=True,
                text=True,
                timeout=5,
                check=True,
            ).stdout.strip()
            or "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def hydra_choices() -> dict[str, str]:
    """The config-group choices of the current Hydra job (``energy: full`` ...), as tags, so
    that ``furniseg.compare`` can name a run by its preset even when no override set it."""
    try:
        from hydra.core.hydra_config import HydraConfig

        choices = HydraConfig.get().runtime.choices
    except (ValueError, ImportError):
        return {}
    return {
        f"furniseg.choice.{k}": str(v)
        for k, v in choices.items()
        if v is not None and not str(k).startswith("hydra")
    }


def _create_run(cl, experiment_id: str, tags: dict[str, str]):
    """``create_run`` that is safe to retry: a run already made by a failed attempt is reused."""
    uid = tags[UID_TAG]
    for attempt in range(_RETRIES):
        try:
            return cl.create_run(experiment_id, tags=tags)
        except Exception as exc:
            if attempt == _RETRIES - 1 or not is_transient(exc):
                raise
            _backoff(attempt, exc)
            found = retrying(cl.search_runs, [experiment_id], f"tags.`{UID_TAG}` = '{uid}'")
            if found:
                return found[0]
    raise AssertionError("unreachable")


class Run:
    """A live MLflow run, logged through the client."""

    def __init__(
        self,
        uri: str | None,
        experiment: str,
        name: str | None = None,
        tags: Mapping[str, str] | None = None,
        parent_id: str | None = None,
    ) -> None:
        self.client = client(uri)
        self.experiment_id = ensure_experiment(self.client, experiment)
        all_tags = {
            "furniseg.version": __version__,
            "mlflow.source.git.commit": git_commit(),
            UID_TAG: uuid.uuid4().hex,
            **version_tags(),  # furniseg.lib.numpy ...: figures are comparable when these agree
            **hydra_choices(),
        }
        if name:
            all_tags["mlflow.runName"] = name
        if parent_id:
            all_tags["mlflow.parentRunId"] = parent_id
        all_tags.update(tags or {})
        self.run = _create_run(self.client, self.experiment_id, all_tags)
        self.id: str = self.run.info.run_id
        self.status: str | None = None

    def log_params(self, params: Mapping[str, str]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v) for k, v in params.items()]
        for i in range(0, len(items), 100):
            retrying(self.client.log_batch, self.id, params=items[i : i + 100])

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0, prefix: str = "") -> None:
        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [Metric(prefix + k, float(v), ts, step) for k, v in metrics.items()]
        for i in range(0, len(items), _BATCH):
            retrying(self.client.log_batch, self.id, metrics=items[i : i + _BATCH])

    def set_tags(self, tags: Mapping[str, str]) -> None:
        from mlflow.entities import RunTag

        retrying(self.client.log_batch, self.id, tags=[RunTag(k, str(v)) for k, v in tags.items()])

    def link_artifacts(self, link: Path, artifact_path: str | None = None) -> bool:
        """:func:`link_artifacts` for this run: True when what is written under ``link`` is
        the run's artifacts already (no :meth:`log_artifacts` needed)."""
        return link_artifacts(self.run.info.artifact_uri, link, artifact_path)

    def log_artifacts(self, local_dir: str | Path, artifact_path: str | None = None) -> None:
        if Path(local_dir).exists() and any(Path(local_dir).iterdir()):
            retrying(self.client.log_artifacts, self.id, str(local_dir), artifact_path)

    def end(self, status: str = "FINISHED") -> None:
        if self.status is None:
            self.status = status
            retrying(self.client.set_terminated, self.id, status)


def sweep_parent_id() -> str | None:
    """The parent run of the current Hydra sweep job, if any: the id the sweep callback wrote
    to the sweep folder, else the environment (workers forked after the sweep started)."""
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


def run_name(overrides: list[str], depth: bool | None = None, limit: int = 60) -> str:
    """A short readable MLflow run name from the command line: the energy preset first,
    then RGB-D or RGB, then the other overrides with paths cut to their last part, at most
    ``limit`` characters ('full rgbd data.n=12 protocol.folds=2'). The whole command line
    stays in the tag ``furniseg.overrides``."""
    energy, rest = None, []
    for o in overrides:
        key, _, value = o.lstrip("+~").partition("=")
        if key == "energy":
            energy = value
        elif key == "depth":
            depth = value == "on" if value in ("on", "off") else depth
        elif not key.startswith("hydra"):
            rest.append(f"{key}={Path(value).name if '/' in value else value}")
    head = [energy or "default"] + ([] if depth is None else ["rgbd" if depth else "rgb"])
    name = " ".join(head + rest)
    return name if len(name) <= limit else name[: limit - 1].rstrip() + "…"
