"""Pictures of a comparison: Fig. 6's bars, confusion heat maps, overlays across runs."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from furniseg.app import visualize as vis
from furniseg.app.compare.query import RunRow
from furniseg.app.compare.tables import PAPER_CONFUSION, normalise
from furniseg.core.types import LABELS


def fig6_png(path: Path, rows: Sequence[RunRow]) -> dict[str, list]:
    """The paper's Fig. 6: structure F1 (left) and mean label accuracy (right) per run.
    Returns the plotted values (written beside the chart, so a test can read them)."""
    plt = vis.pyplot()
    labels = [r.label for r in rows]
    f1 = [float(r.metrics.get("structure/f1", 0.0)) for r in rows]
    acc = [float(r.mean_label_acc) for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.0 + 0.9 * len(rows)) * 1.6, 4.2), dpi=110)
    for ax, vals, title in ((axes[0], f1, "structure F1"), (axes[1], acc, "mean label accuracy")):
        x = np.arange(len(vals))
        bars = ax.bar(x, [100 * v for v in vals], color="#3b75c4")
        for b, v in zip(bars, vals, strict=True):
            ax.text(
                b.get_x() + b.get_width() / 2,
                100 * v + 1,
                f"{100 * v:.1f}",
                ha="center",
                fontsize=8,
            )
        ax.set_xticks(x, labels, rotation=35, ha="right", fontsize=8)
        ax.set_ylim(0, 105)
        ax.set_ylabel("%")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return {"labels": labels, "structure_f1": f1, "mean_label_accuracy": acc}


def confusion_grid_png(
    path: Path, rows: Sequence[RunRow], confusions: dict[str, np.ndarray]
) -> None:
    """Row-normalised confusion heat maps, the paper's matrices first (Table 3)."""
    plt = vis.pyplot()
    panels: list[tuple[str, np.ndarray, np.ndarray | None]] = []
    for name, m in PAPER_CONFUSION.items():
        a = np.array([[np.nan if v is None else v / 100 for v in row] for row in m])
        panels.append((name, a, None))
    panels += [
        (r.label, normalise(confusions[r.run_id]), confusions[r.run_id])
        for r in rows
        if r.run_id in confusions
    ]
    cols = min(4, len(panels))
    nrows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(3.3 * cols, 3.1 * nrows), dpi=110, squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    for ax, (title, norm, counts) in zip(axes.flat, panels, strict=False):
        ax.imshow(np.nan_to_num(norm, nan=0.0), cmap="Blues", vmin=0, vmax=1)
        for i in range(3):
            for j in range(3):
                v = norm[i, j]
                txt = "?" if np.isnan(v) else f"{100 * v:.0f}%"
                if counts is not None:
                    txt += f"\n({int(counts[i, j])})"
                ax.text(
                    j,
                    i,
                    txt,
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if not np.isnan(v) and v > 0.5 else "black",
                )
        ax.set_xticks(range(3), LABELS, fontsize=8)
        ax.set_yticks(range(3), LABELS, fontsize=8)
        ax.set_xlabel("predicted", fontsize=8)
        ax.set_ylabel("true", fontsize=8)
        ax.set_title(title if len(title) < 40 else title[:37] + "...", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def stack_overlays(path: Path, pictures: Sequence[tuple[str, np.ndarray]]) -> None:
    """The same test image segmented by each run, one above the other, each titled."""
    width = max(p.shape[1] for _, p in pictures)
    parts = []
    for label, pic in pictures:
        pad = np.full((pic.shape[0], width, 3), 255, np.uint8)
        pad[:, : pic.shape[1]] = pic
        parts += [vis.label_strip(width, label), pad]
    vis.save_png(path, np.vstack(parts))


def read_png(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise OSError(f"{path}: not a readable image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
