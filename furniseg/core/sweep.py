"""A Hydra callback that makes one MLflow parent run per sweep, in the launching process.

The experiment and the store are created before any job starts, so parallel jobs never
race on a fresh database; each job finds the parent's id in the sweep folder (and in the
environment, for launchers whose workers are forked after the sweep starts).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from furniseg.core.tracking import PARENT_ENV, PARENT_FILE, Run, client


class SweepCallback(Callback):
    def __init__(self) -> None:
        self.run: Run | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        tr = config.get("tracking") or {}
        overrides = list(config.hydra.overrides.task)
        self.run = Run(tr.get("uri"), tr.get("experiment", "furniseg"), name="sweep: " + " ".join(overrides),
                       tags={"furniseg.sweep": "true", "furniseg.overrides": " ".join(overrides)[:5000]})
        sweep_dir = Path(str(config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_FILE).write_text(self.run.id)
        os.environ[PARENT_ENV] = self.run.id
        print(f"MLflow sweep (parent) run: {self.run.id}")

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.run is None:
            return
        cl = client((config.get("tracking") or {}).get("uri"))
        children = cl.search_runs([self.run.experiment_id], f"tags.mlflow.parentRunId = '{self.run.id}'")
        failed = [r for r in children if r.info.status != "FINISHED"]
        self.run.set_tags({"furniseg.children": str(len(children))})
        self.run.end("FAILED" if failed or not children else "FINISHED")
        os.environ.pop(PARENT_ENV, None)
