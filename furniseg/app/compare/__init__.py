"""``python -m furniseg.compare``: compare the runs of a sweep.

Reads the runs with the MLflow client and writes, to a folder and as artifacts (``compare/``)
of the sweep's parent run (the default folder ``runs/compare/<parent run id>`` is a link to
those, stored once, when the artifacts are on this machine): ``tables.md`` (the paper's Tables 1-3 with the paper's numbers
beside ours, Fig. 6 as numbers, proposals and timing), ``fig6_energy.png`` (structure F1 and
mean label accuracy per run), ``confusion.png`` (heat maps), ``overlays/`` (the same test
images across runs) and ``compare.json`` (every number shown, for tools and tests).
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from furniseg.app.compare import charts, tables
from furniseg.app.compare.query import RunRow, Selection, select
from furniseg.app.tracking import client, link_artifacts, retrying


@dataclass
class Report:
    selection: Selection
    out: Path
    markdown: str


def _download(cl, run_id: str, path: str, dst: Path) -> Path | None:
    try:
        return Path(retrying(cl.download_artifacts, run_id, path, str(dst)))
    except Exception:  # a run without that artifact (e.g. no detected IE): nothing to show
        return None


def _confusions(cl, rows: list[RunRow], tmp: Path) -> dict[str, np.ndarray]:
    out = {}
    for r in rows:
        p = _download(cl, r.run_id, "confusion.npy", tmp / r.run_id)
        if p is not None and p.exists():
            out[r.run_id] = np.load(p)
    return out


def _overlays(cl, rows: list[RunRow], tmp: Path, out: Path, n: int) -> list[str]:
    """Stack the overlays that every run has (same fold, same image) for the first n images."""
    names = None
    for r in rows:
        have = {Path(a.path).name for a in retrying(cl.list_artifacts, r.run_id, "overlays")}
        names = have if names is None else names & have
    written = []
    for name in sorted(names or [])[:n]:
        pics = []
        for r in rows:
            p = _download(cl, r.run_id, f"overlays/{name}", tmp / r.run_id)
            if p is not None:
                pics.append((r.label, charts.read_png(p)))
        if pics:
            charts.stack_overlays(out / "overlays" / name, pics)
            written.append(name)
    return written


def compare(
    experiment: str | None = None,
    parent: str | None = None,
    out: str | Path | None = None,
    tracking_uri: str | None = None,
    overlays: int = 4,
    log: bool = True,
) -> Report:
    """Write the comparison of the selected runs (see ``query.select``); log it to the parent."""
    cl = client(tracking_uri)
    sel = select(cl, experiment, parent)
    rows = sel.rows
    folder = (
        Path(out) if out else Path.cwd() / "runs" / "compare" / (sel.parent_id or sel.experiment)
    )
    # the default folder of a sweep is a link to its parent's artifact "compare" where the
    # artifacts are on this machine: written once, nothing to copy
    in_store = (
        log
        and not out
        and sel.parent_id is not None
        and link_artifacts(retrying(cl.get_run, sel.parent_id).info.artifact_uri, folder, "compare")
    )
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        confusions = _confusions(cl, rows, Path(tmp))
        shown = _overlays(cl, rows, Path(tmp), folder, overlays)
    title = f"## furniseg comparison: experiment {sel.experiment!r}" + (
        f", sweep {sel.parent_id}"
        if sel.parent_id
        else f", its latest {len(rows)} run(s) (no sweep)"
        if sel.latest
        else ""
    )
    md = (
        "\n\n".join(
            [
                title,
                tables.table1(rows),
                tables.table2(rows),
                tables.table3(rows, confusions),
                tables.fig6_table(rows),
                tables.extra_table(rows),
                *filter(None, [tables.versions_table(rows)]),
            ]
        )
        + "\n"
    )
    if sel.skipped:
        why = ", ".join(f"{i} ({sel.why.get(i, 'no score')})" for i in sel.skipped)
        md += f"\n{len(sel.skipped)} run(s) left out: {why}\n"
    (folder / "tables.md").write_text(md)
    fig6 = charts.fig6_png(folder / "fig6_energy.png", rows)
    if confusions:
        charts.confusion_grid_png(folder / "confusion.png", rows, confusions)
    summary = {
        "experiment": sel.experiment,
        "parent_run_id": sel.parent_id,
        "skipped": sel.skipped,
        "runs": [
            {
                "run_id": r.run_id,
                "label": r.label,
                "optimizer": r.optimizer,
                "depth": r.depth,
                "energy": r.energy,
                "metrics": r.metrics,
                "versions": r.versions,
            }
            for r in rows
        ],
        "fig6": fig6,
        "overlays": shown,
        "confusion": {k: v.astype(int).tolist() for k, v in confusions.items()},
    }
    (folder / "compare.json").write_text(json.dumps(summary, indent=2, sort_keys=True))
    if log and sel.parent_id and not in_store:
        retrying(cl.log_artifacts, sel.parent_id, str(folder), "compare")
    return Report(sel, folder, md)
