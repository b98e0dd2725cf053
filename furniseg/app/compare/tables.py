"""Markdown tables in the shape of the paper's Tables 1-3 (and Fig. 6 as numbers), with the
paper's numbers beside ours. Values are percentages with one decimal, as in the paper."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from furniseg.app.compare.query import RunRow
from furniseg.app.summary import PAPER
from furniseg.core.types import LABELS

# Table 3 of the paper, rows = true class, columns = predicted, in %. The RGB-D matrix is
# only partly legible in the published text: its off-diagonal drawer/shelf cells are unknown.
PAPER_CONFUSION: dict[str, list[list[float | None]]] = {
    "paper 2017, RGB": [[75.4, 1.5, 23.1], [3.7, 77.0, 19.3], [12.9, 44.4, 42.7]],
    "paper 2017, RGB-D": [[99.3, 0.7, 0.0], [None, 96.2, None], [None, None, 98.8]],
}


def pct(v: float | None) -> str:
    return "–" if v is None or v != v else f"{100 * v:.1f}"  # v != v: NaN


def _paper(v: float | None) -> str:
    return "–" if v is None else f"{v:.1f}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _describe(r: RunRow) -> list[str]:
    return [r.label, r.optimizer, "RGB-D" if r.depth else "RGB", r.energy]


def table1(rows: Sequence[RunRow]) -> str:
    """Table 1: structure inference (precision, recall, F1 at IoU > 0.65, labels ignored)."""
    head = ["run", "optimizer", "input", "energy", "precision", "recall", "F1"]
    out = [[name, "", "", "", *(_paper(v) for v in vals[:3])] for name, vals in PAPER.items()]
    out += [
        _describe(r)
        + [
            pct(r.metrics.get(k))
            for k in ("structure/precision", "structure/recall", "structure/f1")
        ]
        for r in rows
    ]
    return "### Table 1: structure inference (%)\n\n" + _table(head, out)


def table2(rows: Sequence[RunRow]) -> str:
    """Table 2: label accuracy over correctly detected IEs, by true class, and the combined
    segmentation score (structure recall x mean label accuracy, §4.1)."""
    head = ["run", "optimizer", "input", "energy", "door", "drawer", "shelf", "mean", "combined"]
    out = []
    for name, vals in PAPER.items():
        out.append(
            [
                name,
                "",
                "",
                "",
                *(_paper(v) for v in vals[3:6]),
                _paper(float(np.mean(vals[3:6]))),
                _paper(vals[6]),
            ]
        )
    for r in rows:
        out.append(
            _describe(r)
            + [pct(r.metrics.get(f"label/acc_{n}")) for n in LABELS]
            + [pct(r.mean_label_acc), pct(r.metrics.get("segmentation/combined"))]
        )
    return "### Table 2: label accuracy of correctly detected IEs (%)\n\n" + _table(head, out)


def normalise(conf: np.ndarray) -> np.ndarray:
    """Row-normalised confusion (each true class sums to 1; a class never detected is NaN)."""
    conf = np.asarray(conf, dtype=float)
    n = conf.sum(axis=1, keepdims=True)
    return np.where(n > 0, conf / np.maximum(n, 1), np.nan)


def table3(rows: Sequence[RunRow], confusions: dict[str, np.ndarray]) -> str:
    """Table 3: confusion of the labels of detected IEs, rows = truth, columns = prediction."""
    head = ["matrix", "truth \\ prediction", *LABELS]
    out = []
    for name, m in PAPER_CONFUSION.items():
        out += [[name if i == 0 else "", LABELS[i], *(_paper(v) for v in m[i])] for i in range(3)]
    for r in rows:
        if r.run_id not in confusions:
            continue
        n = normalise(confusions[r.run_id])
        out += [[r.label if i == 0 else "", LABELS[i], *(pct(v) for v in n[i])] for i in range(3)]
    return "### Table 3: confusion of the labels of detected IEs (%)\n\n" + _table(head, out)


def fig6_table(rows: Sequence[RunRow]) -> str:
    """Fig. 6 as numbers: structure F1 and mean label accuracy per run (energy preset)."""
    head = ["run", "energy", "structure F1", "mean label accuracy"]
    out = [
        [r.label, r.energy, pct(r.metrics.get("structure/f1")), pct(r.mean_label_acc)] for r in rows
    ]
    return "### Fig. 6: energy terms (%)\n\n" + _table(head, out)


def extra_table(rows: Sequence[RunRow]) -> str:
    """What the paper does not tabulate: proposal recall, pool size, times, sampler rate."""
    keys = [
        ("proposals/recall_initial", "prop. recall init", True),
        ("proposals/recall", "prop. recall", True),
        ("proposals/pool_size", "pool size", False),
        ("time/per_image_s", "s / image", False),
        ("time/train_s", "train s / fold", False),
        ("sampler/proposals_per_s", "proposals / s", False),
    ]
    head = ["run", *(k[1] for k in keys)]
    out = []
    for r in rows:
        cells = [r.label]
        for key, _, is_pct in keys:
            v = r.metrics.get(key)
            cells.append(pct(v) if is_pct else ("–" if v is None else f"{v:.3g}"))
        out.append(cells)
    return "### Proposals and timing\n\n" + _table(head, out)


def versions_table(rows: Sequence[RunRow]) -> str | None:
    """The libraries whose versions (``furniseg.lib.*`` tags), or the machine facts
    (``furniseg.machine.*``), that differ between the runs, one column per run; None when
    they agree. Rounding differences between library releases
    can move a run's figures by a point or two (docs/results.md, "Reproducibility"), so a
    comparison across installs says so."""
    versions = [r.versions for r in rows]
    libs = sorted({lib for v in versions for lib in v})
    differ = [lib for lib in libs if len({v.get(lib, "–") for v in versions}) > 1]
    if not differ:
        return None
    head = ["library", *(r.label for r in rows)]
    out = [[lib, *(v.get(lib, "–") for v in versions)] for lib in differ]
    return (
        "### Library versions differ\n\n"
        "These runs were made with different installs or on different machines (`machine "
        "...` rows: the CPU, its widest vector extension, the C library); a difference of a "
        'point or two between them can come from the libraries\' rounding alone ("–": a run '
        "made before furniseg recorded it).\n\n" + _table(head, out)
    )
