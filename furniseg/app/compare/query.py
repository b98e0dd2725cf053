"""Which runs to compare: a sweep's children, read through the MLflow client."""

from __future__ import annotations

import shlex
from dataclasses import dataclass, field
from typing import Any

from furniseg.app.tracking import SWEEP_TAG, retrying
from furniseg.app.versions import MACHINE_PREFIX, TAG_PREFIX
from furniseg.core.errors import InputError

REQUIRED = ("structure/precision", "structure/recall", "structure/f1")


@dataclass
class RunRow:
    """One run as a row of the comparison."""

    run_id: str
    label: str
    metrics: dict[str, float]
    params: dict[str, str]
    tags: dict[str, str]
    status: str

    @property
    def optimizer(self) -> str:
        return self.params.get("optimizer.name", "?")

    @property
    def depth(self) -> bool:
        return self.params.get("depth.enabled", "False") == "True"

    @property
    def energy(self) -> str:
        return self.tags.get("furniseg.choice.energy", "?")

    @property
    def versions(self) -> dict[str, str]:
        """The libraries the run recorded (``furniseg.lib.<name>`` tags): name -> version,
        and the machine (``furniseg.machine.<name>``: ``machine cpu`` -> its model ...);
        empty for a run made before furniseg recorded them."""
        libs = {
            k.removeprefix(TAG_PREFIX): v for k, v in self.tags.items() if k.startswith(TAG_PREFIX)
        }
        return libs | {
            "machine " + k.removeprefix(MACHINE_PREFIX): v
            for k, v in self.tags.items()
            if k.startswith(MACHINE_PREFIX)
        }

    @property
    def mean_label_acc(self) -> float:
        if "label/acc_mean" in self.metrics:
            return self.metrics["label/acc_mean"]
        accs = [
            self.metrics[k]
            for k in ("label/acc_door", "label/acc_drawer", "label/acc_shelf")
            if k in self.metrics
        ]
        return sum(accs) / len(accs) if accs else 0.0


@dataclass
class Selection:
    """The parent run (None for plain runs of an experiment) and the runs to compare."""

    experiment: str
    parent_id: str | None
    rows: list[RunRow] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # ids of runs without a score
    why: dict[str, str] = field(default_factory=dict)  # run id -> why it was left out
    latest: bool = False  # no sweep: the latest top-level runs of the experiment


def _experiments(cl, name: str | None) -> list[Any]:
    if name:
        exp = retrying(cl.get_experiment_by_name, name)
        if exp is None:
            known = ", ".join(e.name for e in retrying(cl.search_experiments))
            raise InputError(
                f"experiment={name}: no such MLflow experiment (known: {known or 'none'})"
            )
        return [exp]
    return list(retrying(cl.search_experiments))


def latest_sweep(cl, experiment: str | None) -> Any | None:
    """The most recently started sweep parent run, in one experiment or in all."""
    exps = _experiments(cl, experiment)
    if not exps:
        return None
    found = retrying(
        cl.search_runs,
        [e.experiment_id for e in exps],
        f"tags.`{SWEEP_TAG}` = 'true'",
        order_by=["attributes.start_time DESC"],
        max_results=1,
    )
    return found[0] if found else None


def distinguishing_labels(runs: list[Any]) -> list[str]:
    """Name each run by the overrides that differ between the runs (``energy=cover``), so a
    table row says what changed; the run name when nothing does."""
    toks = [shlex.split(r.data.tags.get("furniseg.overrides", "")) for r in runs]
    common = set.intersection(*(set(t) for t in toks)) if toks else set()
    labels = []
    for r, t in zip(runs, toks, strict=True):
        own = [x.lstrip("+") for x in t if x not in common and not x.startswith("hydra")]
        labels.append(" ".join(own) or r.data.tags.get("mlflow.runName") or r.info.run_id[:8])
    seen: dict[str, int] = {}
    for i, lab in enumerate(labels):  # identical labels (repeated jobs) get the run id
        seen[lab] = seen.get(lab, 0) + 1
        if labels.count(lab) > 1:
            labels[i] = f"{lab} ({runs[i].info.run_id[:8]})"
    return labels


#: how many of the latest runs are compared when there is no sweep
LATEST = 20


def _latest_used(cl, exps: list[Any]) -> Any | None:
    """The experiment whose latest run started last (None without runs)."""
    best, start = None, -1
    for e in exps:
        found = retrying(
            cl.search_runs,
            [e.experiment_id],
            "",
            order_by=["attributes.start_time DESC"],
            max_results=1,
        )
        if found and (found[0].info.start_time or 0) > start:
            best, start = e, found[0].info.start_time or 0
    return best


def _why_left_out(run: Any) -> str:
    if run.info.status != "FINISHED":
        return run.info.status
    if run.data.tags.get("furniseg.protocol") == "full":
        return "protocol=full: no held-out score"
    return "no score"


def select(cl, experiment: str | None = None, parent: str | None = None) -> Selection:
    """The children of ``parent``, else of the latest sweep (in ``experiment`` or in all),
    else the latest :data:`LATEST` top-level finished runs of ``experiment`` (or of the
    experiment used last). Raises InputError on nothing to compare."""
    from mlflow.exceptions import MlflowException

    if parent:
        try:
            prun = retrying(cl.get_run, parent)
        except MlflowException as exc:
            raise InputError(f"parent={parent}: no such MLflow run") from exc
    else:
        prun = latest_sweep(cl, experiment)
    if prun is not None:
        exp_id = prun.info.experiment_id
        runs = retrying(
            cl.search_runs,
            [exp_id],
            f"tags.mlflow.parentRunId = '{prun.info.run_id}'",
            order_by=["attributes.start_time ASC"],
            max_results=50000,
        )
        exp_name = retrying(cl.get_experiment, exp_id).name
    else:
        exps = _experiments(cl, experiment)
        exp = exps[0] if experiment else _latest_used(cl, exps)
        if exp is None:
            raise InputError(
                "no runs to compare (run `python -m furniseg +energy=full` or a sweep with -m "
                "first, or pass experiment=NAME / parent=RUN_ID)"
            )
        runs = [
            r
            for r in retrying(
                cl.search_runs,
                [exp.experiment_id],
                "attributes.status = 'FINISHED'",
                order_by=["attributes.start_time DESC"],
                max_results=50000,
            )
            if "mlflow.parentRunId" not in r.data.tags and r.data.tags.get(SWEEP_TAG) != "true"
        ]
        runs = runs[:LATEST][::-1]  # the latest runs, oldest first
        exp_name = exp.name
    where = f"parent run {prun.info.run_id}" if prun is not None else f"experiment {exp_name!r}"
    good = [
        r
        for r in runs
        if r.info.status == "FINISHED" and all(k in r.data.metrics for k in REQUIRED)
    ]
    if not good:
        raise InputError(f"no finished runs with metrics in {where} ({len(runs)} runs in all)")
    good_ids = {r.info.run_id for r in good}
    left = [r for r in runs if r.info.run_id not in good_ids]
    sel = Selection(
        exp_name,
        prun.info.run_id if prun is not None else None,
        skipped=[r.info.run_id for r in left],
        why={r.info.run_id: _why_left_out(r) for r in left},
        latest=prun is None,
    )
    for r, label in zip(good, distinguishing_labels(good), strict=True):
        sel.rows.append(
            RunRow(
                r.info.run_id,
                label,
                dict(r.data.metrics),
                dict(r.data.params),
                dict(r.data.tags),
                r.info.status,
            )
        )
    return sel
