"""A Hydra callback that makes one MLflow parent run per sweep, in the launching process.

The experiment and the store are created before any job starts, so parallel jobs never
race on a fresh database; each job finds the parent's id in the sweep folder (and in the
environment, for launchers whose workers are forked after the sweep starts). The parent
is ended FINISHED when every child finished, else FAILED (KILLED when a child was), also
when the sweep dies half-way (Hydra skips ``on_multirun_end`` then, so an ``atexit`` hook
ends it).

With a launcher whose jobs run in this process's children (joblib), a SIGTERM or SIGINT to
this process alone (``kill PID``, ``kill -INT PID``) is passed on to the workers as a
SIGTERM, and waited for: each stops its job as its own SIGTERM would (the child run KILLED,
the finished images kept) and then exits, so that it takes no further job -- once every other
worker has ended its job too, since the pool kills the rest when one exits; the sweep exits
143 (130). A worker ignores any signal after its first, so a Ctrl-C that reached the whole
group is not followed by a SIGTERM that cuts its clean-up short. A child its worker could
not end (the worker was killed first) is ended KILLED here. Without this, after a SIGTERM
the launching process died at once, its parent run stayed RUNNING and the workers,
orphaned, ran the rest of the sweep; after a SIGINT joblib killed the workers mid-job.
"""

from __future__ import annotations

import atexit
import os
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from furniseg.app.parallel import JOB_CORES_ENV, SWEEP_JOBS_ENV, cores_per_job, usable_cores
from furniseg.app.signals import (
    STOPPED_DIR_ENV,
    WORKER_OF_ENV,
    stop_on_sigterm,
    stop_once_on_sigint,
)
from furniseg.app.tracking import PARENT_ENV, PARENT_FILE, SWEEP_TAG, Run, retrying, run_name


def runs_jobs_in_children(config: DictConfig) -> bool:
    """True for a launcher that runs the jobs in child processes of this one (joblib's);
    not for the basic one (jobs in this process) nor submitit's (jobs of a scheduler, or
    local processes it manages and signals itself)."""
    target = str(OmegaConf.select(config, "hydra.launcher._target_", default="") or "")
    return "joblib" in target.lower()


def share_cores(config: DictConfig) -> None:
    """Give each job its share of the cores (:data:`JOB_CORES_ENV`, which the jobs inherit),
    for a launcher that runs jobs side by side on this machine: a job's ``n_jobs=-1`` is then
    its share, not every core (app/parallel.py). Left unset for the basic launcher and for
    Slurm, where a job may use every core it sees."""
    launcher = OmegaConf.to_container(config.hydra.launcher, resolve=True)
    jobs = os.environ.get(SWEEP_JOBS_ENV, "")
    share = cores_per_job(
        launcher if isinstance(launcher, dict) else {},
        int(jobs) if jobs.isdigit() else None,
        usable_cores(),
    )
    if share is None:
        os.environ.pop(JOB_CORES_ENV, None)
    else:
        os.environ[JOB_CORES_ENV] = str(share)


def sweep_overrides(config: DictConfig) -> list[str]:
    """The sweep as the user asked for it: command-line overrides plus the sweeper's
    ``params`` (where named sweeps such as ``+experiment=energy_ablation`` put theirs)."""
    out = [str(o) for o in config.hydra.overrides.task]
    params = OmegaConf.select(config, "hydra.sweeper.params")
    if params:
        out += [f"{k}={v}" for k, v in OmegaConf.to_container(params, resolve=False).items()]
    return out


class SweepCallback(Callback):
    """``compare: true`` (set by the named sweeps) prints ``furniseg.compare``'s tables for
    the sweep when it has ended."""

    def __init__(self, compare: bool = False) -> None:
        self.run: Run | None = None
        self.compare = compare
        self.uri: str | None = None
        self.children_local = False
        self._signals = ExitStack()
        self._ended = False  # on_multirun_end ran: the launcher returned every job

    def __getstate__(self) -> dict[str, Any]:
        # launchers pickle the callbacks into their workers; the parent run stays here
        return {**self.__dict__, "run": None, "_signals": None}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        tr = config.get("tracking") or {}
        overrides = sweep_overrides(config)
        choices = config.hydra.runtime.choices
        tags = {
            SWEEP_TAG: "true",
            "furniseg.overrides": " ".join(overrides)[:5000],
            "furniseg.launcher": str(choices.get("hydra/launcher", "basic")),
            "furniseg.sweep_dir": str(Path(str(config.hydra.sweep.dir)).resolve()),
        }
        if choices.get("experiment"):
            tags["furniseg.sweep_preset"] = str(choices.get("experiment"))
        self.uri = tr.get("uri")
        self.run = Run(
            self.uri,
            tr.get("experiment", "furniseg"),
            name="sweep " + run_name(overrides, limit=54),
            tags=tags,
        )
        sweep_dir = Path(str(config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_FILE).write_text(self.run.id)
        os.environ[PARENT_ENV] = self.run.id
        atexit.register(self._finish)
        share_cores(config)
        self.children_local = runs_jobs_in_children(config)
        if self.children_local:
            os.environ[WORKER_OF_ENV] = str(os.getpid())
            # where stopped workers say so, to exit together (signals.wait_for_fellow_workers)
            stopped = tempfile.TemporaryDirectory(prefix="furniseg-stopped-")
            os.environ[STOPPED_DIR_ENV] = self._signals.enter_context(stopped)
            self._signals.enter_context(stop_on_sigterm(forward=True))
            self._signals.enter_context(stop_once_on_sigint(forward=True))
        print(f"MLflow sweep (parent) run: {self.run.id}")

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._ended = True
        self._finish()
        if self.compare and self.run is not None and self.run.status == "FINISHED":
            from furniseg.app.compare import compare

            try:
                print(compare(parent=self.run.id, tracking_uri=self.uri).markdown)
            except Exception as exc:  # the sweep itself succeeded; say why there is no table
                print(f"furniseg.compare failed: {str(exc).splitlines()[0] if str(exc) else exc}")

    def _finish(self) -> None:
        """End the parent from its children's states (idempotent)."""
        if self._signals is not None:
            self._signals.close()
            os.environ.pop(STOPPED_DIR_ENV, None)
        run = self.run
        if run is None or run.status is not None:
            return
        children = retrying(
            run.client.search_runs,
            [run.experiment_id],
            f"tags.mlflow.parentRunId = '{run.id}'",
            max_results=50000,
        )
        states = [r.info.status for r in children]
        if self.children_local and not self._ended:
            # the sweep stopped half-way and the launcher has killed its workers: a child
            # still RUNNING lost its process before it could end itself
            for i, r in enumerate(children):
                if states[i] == "RUNNING":
                    retrying(run.client.set_terminated, r.info.run_id, "KILLED")
                    states[i] = "KILLED"
        run.set_tags(
            {
                "furniseg.children": str(len(children)),
                "furniseg.children_finished": str(states.count("FINISHED")),
            }
        )
        if children and all(s == "FINISHED" for s in states):
            run.end("FINISHED")
        else:
            run.end("KILLED" if "KILLED" in states else "FAILED")
        if os.environ.get(PARENT_ENV) == run.id:
            os.environ.pop(PARENT_ENV, None)
            os.environ.pop(JOB_CORES_ENV, None)
