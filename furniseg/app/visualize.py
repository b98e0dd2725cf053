"""Pictures: overlays (input | ground truth | prediction), pools, confusion matrices, traces."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from furniseg.core.types import LABELS

# RGB colours: door blue, drawer orange, shelf green (colour-blind friendly pairing)
COLORS: tuple[tuple[int, int, int], ...] = ((40, 110, 230), (245, 140, 20), (40, 180, 80))


def draw_boxes(
    rgb: np.ndarray,
    boxes: np.ndarray,
    labels: np.ndarray | None = None,
    quads: np.ndarray | None = None,
    thickness: int = 2,
    color: tuple[int, int, int] | None = None,
) -> np.ndarray:
    out = np.ascontiguousarray(rgb.copy())
    if out.ndim == 2:
        out = cv2.cvtColor(out, cv2.COLOR_GRAY2RGB)
    n = len(boxes) if quads is None else len(quads)
    for i in range(n):
        c = (
            color
            if color is not None
            else COLORS[int(labels[i]) % 3]
            if labels is not None
            else (255, 0, 0)
        )
        if quads is not None:
            pts = np.round(quads[i]).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(out, [pts], True, c, thickness, cv2.LINE_AA)
        else:
            x0, y0, x1, y1 = boxes[i]
            cv2.rectangle(
                out,
                (int(round(x0)), int(round(y0))),
                (int(round(x1)) - 1, int(round(y1)) - 1),
                c,
                thickness,
                cv2.LINE_AA,
            )
    return out


def label_strip(width: int, text: str) -> np.ndarray:
    strip = np.full((22, width, 3), 255, np.uint8)
    cv2.putText(strip, text, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return strip


def legend(width: int) -> np.ndarray:
    strip = np.full((22, width, 3), 255, np.uint8)
    x = 4
    for name, c in zip(LABELS, COLORS, strict=True):
        cv2.rectangle(strip, (x, 5), (x + 12, 17), c, -1)
        cv2.putText(
            strip, name, (x + 16, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA
        )
        x += 80
    return strip


def side_by_side(panels: Sequence[np.ndarray], titles: Sequence[str]) -> np.ndarray:
    h = max(p.shape[0] for p in panels)
    cols = []
    for p, t in zip(panels, titles, strict=True):
        if p.ndim == 2:
            p = cv2.cvtColor(p, cv2.COLOR_GRAY2RGB)
        pad = np.full((h, p.shape[1], 3), 255, np.uint8)
        pad[: p.shape[0]] = p
        cols.append(np.vstack([label_strip(p.shape[1], t), pad]))
        cols.append(np.full((h + 22, 6, 3), 255, np.uint8))
    img = np.hstack(cols[:-1])
    return np.vstack([img, legend(img.shape[1])])


def overlay(
    rgb: np.ndarray,
    gt_boxes: np.ndarray,
    gt_labels: np.ndarray,
    pred_quads: np.ndarray,
    pred_labels: np.ndarray,
) -> np.ndarray:
    """Input | ground truth | prediction, in image pixels."""
    return side_by_side(
        [
            rgb,
            draw_boxes(rgb, gt_boxes, gt_labels),
            draw_boxes(rgb, np.zeros((0, 4)), pred_labels, quads=pred_quads),
        ],
        ["input", "ground truth", "prediction"],
    )


def pool_picture(
    front_rgb: np.ndarray, edges: np.ndarray, boxes: np.ndarray, max_boxes: int = 400
) -> np.ndarray:
    """Edge map | proposal pool drawn thin over the front."""
    e = (np.clip(edges, 0, 1) * 255).astype(np.uint8)
    pool = draw_boxes(front_rgb // 2 + 64, boxes[:max_boxes], thickness=1, color=(220, 30, 30))
    return side_by_side([e, pool], ["edge map", f"proposals ({len(boxes)})"])


def save_png(path: str | Path, rgb: np.ndarray) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


class _FontCacheNotice(logging.Filter):
    """Drops matplotlib's notice that it is building its font cache (logged as a warning
    when the first scan of the system's fonts takes over 5 s; nothing is wrong)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "building the font cache" not in record.getMessage()


def quiet_matplotlib() -> None:
    """Matplotlib's INFO lines (``generated new fontManager``, fonts it could not read)
    and its font-cache notice kept off the terminal, whose root logger Hydra sets to INFO;
    its other warnings and errors still come through. A level set on the ``matplotlib``
    logger beforehand (to debug it) is kept."""
    mpl = logging.getLogger("matplotlib")
    if mpl.level == logging.NOTSET:
        mpl.setLevel(logging.WARNING)
    fm = logging.getLogger("matplotlib.font_manager")
    if not any(isinstance(f, _FontCacheNotice) for f in fm.filters):
        fm.addFilter(_FontCacheNotice())


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display), quiet
    (:func:`quiet_matplotlib`, before the import that loads the font cache)."""
    quiet_matplotlib()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def confusion_png(path: str | Path, conf: np.ndarray, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3.6, 3.2), dpi=110)
    norm = conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    for i in range(conf.shape[0]):
        for j in range(conf.shape[1]):
            ax.text(
                j,
                i,
                f"{int(conf[i, j])}",
                ha="center",
                va="center",
                color="white" if norm[i, j] > 0.5 else "black",
                fontsize=9,
            )
    ax.set_xticks(range(3), LABELS)
    ax.set_yticks(range(3), LABELS)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def trace_png(path: str | Path, traces: Sequence[tuple[str, Sequence[float]]]) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3), dpi=110)
    for name, tr in traces:
        ax.plot(np.asarray(tr, dtype=float), label=name, lw=1)
    ax.set_xlabel("temperature step")
    ax.set_ylabel("energy")
    ax.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
