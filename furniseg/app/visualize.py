"""Pictures: overlays (input | ground truth | prediction), pools, confusion matrices, traces."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from furniseg.core import evaluation as ev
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


FONT = cv2.FONT_HERSHEY_SIMPLEX
STRIP = 22  # height of a title or legend row, in pixels
#: marks of what went wrong in an overlay: true elements missed, predictions matching none
WRONG = (220, 20, 60)
#: the true elements in the proposals picture
TRUTH = (235, 50, 220)

#: a legend entry: (text, colour, mark), mark one of "fill", "box", "dashed", "cross", "ramp"
Key = tuple[str, tuple[int, int, int], str]
LABEL_KEYS: tuple[Key, ...] = tuple(
    (name, c, "fill") for name, c in zip(LABELS, COLORS, strict=True)
)


def _ramp(n: int) -> np.ndarray:
    """``n`` RGB colours of the viridis ramp, dark violet (low) to yellow (high)."""
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(-1, 1), cv2.COLORMAP_VIRIDIS)
    idx = np.round(np.linspace(0, 255, max(n, 1))).astype(int)
    return lut[idx, 0, ::-1].astype(np.float32)


def _text(img: np.ndarray, text: str, x: int, y: int, max_w: int, scale: float = 0.5) -> None:
    """``text`` with its baseline at (x, y), made smaller (then cut) to fit ``max_w``."""
    while scale > 0.35 and cv2.getTextSize(text, FONT, scale, 1)[0][0] > max_w:
        scale -= 0.05
    while len(text) > 3 and cv2.getTextSize(text, FONT, scale, 1)[0][0] > max_w:
        text = text[:-3].rstrip() + ".."
    cv2.putText(img, text, (x, y), FONT, scale, (0, 0, 0), 1, cv2.LINE_AA)


def label_strip(width: int, text: str) -> np.ndarray:
    strip = np.full((STRIP, width, 3), 255, np.uint8)
    _text(strip, text, 4, 16, width - 8)
    return strip


def dashed_rect(
    img: np.ndarray,
    box: Sequence[float],
    color: tuple[int, int, int],
    thickness: int = 2,
    dash: int = 6,
) -> None:
    """A dashed rectangle outline of the box (x0, y0, x1, y1), drawn in place."""
    x0, y0 = int(round(box[0])), int(round(box[1]))
    x1, y1 = int(round(box[2])) - 1, int(round(box[3])) - 1
    for (ax, ay), (bx, by) in (
        ((x0, y0), (x1, y0)),
        ((x1, y0), (x1, y1)),
        ((x1, y1), (x0, y1)),
        ((x0, y1), (x0, y0)),
    ):
        length = max(abs(bx - ax), abs(by - ay))
        for s in range(0, length + 1, 2 * dash):
            e = min(s + dash, length)
            p = (ax + (bx - ax) * s // max(length, 1), ay + (by - ay) * s // max(length, 1))
            q = (ax + (bx - ax) * e // max(length, 1), ay + (by - ay) * e // max(length, 1))
            cv2.line(img, p, q, color, thickness, cv2.LINE_8)


def cross(
    img: np.ndarray, quad: np.ndarray, color: tuple[int, int, int], thickness: int = 2
) -> None:
    """The quad's two diagonals, drawn in place: this element is wrong."""
    q = np.round(np.asarray(quad)).astype(np.int32)
    cv2.line(img, tuple(map(int, q[0])), tuple(map(int, q[2])), color, thickness, cv2.LINE_8)
    cv2.line(img, tuple(map(int, q[1])), tuple(map(int, q[3])), color, thickness, cv2.LINE_8)


def _swatch(strip: np.ndarray, x: int, y: int, color: tuple[int, int, int], mark: str) -> int:
    """Draw a legend entry's mark with its top left at (x, y); its width."""
    if mark == "ramp":
        for i, c in enumerate(_ramp(36)):
            strip[y : y + 12, x + i] = c
        return 36
    if mark == "fill":
        cv2.rectangle(strip, (x, y), (x + 12, y + 12), color, -1)
    elif mark == "box":
        cv2.rectangle(strip, (x, y), (x + 12, y + 12), color, 2)
    elif mark == "dashed":
        dashed_rect(strip, (x, y, x + 13, y + 13), color, 2, dash=3)
    elif mark == "cross":
        cv2.rectangle(strip, (x, y), (x + 12, y + 12), (150, 150, 150), 1)
        cross(strip, np.array([[x, y], [x + 12, y], [x + 12, y + 12], [x, y + 12]]), color)
    else:
        raise ValueError(f"legend mark {mark!r}: one of fill, box, dashed, cross, ramp")
    return 13


def legend(width: int, keys: Sequence[Key] = LABEL_KEYS) -> np.ndarray:
    """A strip saying what the colours and marks mean (default: the three labels),
    on as many rows as the entries need."""
    rows: list[list[tuple[int, Key]]] = [[]]
    x = 4
    for key in keys:
        w = (36 if key[2] == "ramp" else 13) + 4
        w += cv2.getTextSize(key[0], FONT, 0.45, 1)[0][0] + 16
        if rows[-1] and x + w > width:
            rows.append([])
            x = 4
        rows[-1].append((x, key))
        x += w
    strip = np.full((STRIP * len(rows), width, 3), 255, np.uint8)
    for r, row in enumerate(rows):
        for x, (text, color, mark) in row:
            sw = _swatch(strip, x, r * STRIP + 5, color, mark)
            cv2.putText(
                strip, text, (x + sw + 4, r * STRIP + 16), FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA
            )
    return strip


def side_by_side(
    panels: Sequence[np.ndarray],
    titles: Sequence[str],
    footer: Callable[[int], np.ndarray] | None = legend,
) -> np.ndarray:
    """The panels in a row, each under its title, above ``footer(width)`` (by default the
    labels' legend; None: nothing)."""
    h = max(p.shape[0] for p in panels)
    cols = []
    for p, t in zip(panels, titles, strict=True):
        if p.ndim == 2:
            p = cv2.cvtColor(p, cv2.COLOR_GRAY2RGB)
        pad = np.full((h, p.shape[1], 3), 255, np.uint8)
        pad[: p.shape[0]] = p
        cols.append(np.vstack([label_strip(p.shape[1], t), pad]))
        cols.append(np.full((h + STRIP, 6, 3), 255, np.uint8))
    img = np.hstack(cols[:-1])
    return img if footer is None else np.vstack([img, footer(img.shape[1])])


def _boxes_of(quads: np.ndarray) -> np.ndarray:
    q = np.asarray(quads, dtype=float).reshape(-1, 4, 2)
    return np.concatenate([q.min(axis=1), q.max(axis=1)], axis=1)


def _inset(box: np.ndarray, by: float) -> np.ndarray:
    x0, y0, x1, y1 = box
    by = min(by, (x1 - x0) / 4, (y1 - y0) / 4)
    return np.array([x0 + by, y0 + by, x1 - by, y1 - by])


@dataclass
class ImageScore:
    """One image's structure score, matched as the run's metrics are
    (furniseg.core.evaluation: one to one at IoU > 0.65, labels ignored)."""

    metrics: dict[str, float]  # structure/precision, structure/recall, structure/f1, ...
    missed: np.ndarray  # indices of the true elements no prediction matches
    false_pos: np.ndarray  # indices of the predictions that match no true element
    labels_right: int  # matched predictions with the true element's label
    n_found: int

    @property
    def text(self) -> str:
        m = self.metrics
        return (
            f"precision {100 * m['structure/precision']:.0f}%  recall "
            f"{100 * m['structure/recall']:.0f}%  F1 {100 * m['structure/f1']:.0f}%  "
            f"(IoU > {ev.IOU_THRESHOLD}): {self.n_found} found, {len(self.missed)} missed, "
            f"{len(self.false_pos)} false; labels right {self.labels_right}/{self.n_found}"
        )


def image_score(
    pred_boxes: np.ndarray, pred_labels: np.ndarray, gt_boxes: np.ndarray, gt_labels: np.ndarray
) -> ImageScore:
    """The :class:`ImageScore` of predictions against the truth (boxes in one frame)."""
    pred_boxes = np.asarray(pred_boxes, dtype=float).reshape(-1, 4)
    gt_boxes = np.asarray(gt_boxes, dtype=float).reshape(-1, 4)
    pred_labels = np.asarray(pred_labels, dtype=np.int64).reshape(-1)
    gt_labels = np.asarray(gt_labels, dtype=np.int64).reshape(-1)
    pi, gi = ev.match(pred_boxes, gt_boxes)
    return ImageScore(
        metrics=ev.metrics(ev.evaluate_image(pred_boxes, pred_labels, gt_boxes, gt_labels)),
        missed=np.setdiff1d(np.arange(len(gt_boxes)), gi),
        false_pos=np.setdiff1d(np.arange(len(pred_boxes)), pi),
        labels_right=int((pred_labels[pi] == gt_labels[gi]).sum()),
        n_found=len(pi),
    )


#: the overlays' legend: the labels, then the marks of misses and false positives
OVERLAY_KEYS: tuple[Key, ...] = (
    *LABEL_KEYS,
    ("missed", WRONG, "dashed"),
    ("false positive", WRONG, "cross"),
)


def mark_misses(panel: np.ndarray, gt_boxes: np.ndarray, missed: np.ndarray) -> None:
    """Outline the missed true elements dashed red, just inside their boxes (in place)."""
    for i in missed:
        dashed_rect(panel, _inset(np.asarray(gt_boxes[i], dtype=float), 4), WRONG)


def mark_false_positives(panel: np.ndarray, quads: np.ndarray, false_pos: np.ndarray) -> None:
    """Cross out the predictions that match no true element in red (in place)."""
    for j in false_pos:
        cross(panel, quads[j], WRONG)


#: handles (filled) and a door's hinge side (a thick bar along it) in the prediction panel
HANDLE = (255, 200, 0)
HINGE = (20, 20, 20)
ROBOT_KEYS: tuple[Key, ...] = (("handle", HANDLE, "fill"), ("hinge side", HINGE, "fill"))
_SIDE = {"left": (0, 3), "right": (1, 2), "top": (0, 1), "bottom": (3, 2)}


def draw_articulation(
    panel: np.ndarray,
    quads: np.ndarray,
    handles: Sequence[np.ndarray],
    hinges: Sequence[str],
    scale: float = 1.0,
) -> None:
    """Draw each element's handles (filled boxes, ``scale`` times their image pixels) and
    a door's hinge side (a thick dark bar just inside that side of its quad) on ``panel``."""
    quads = np.asarray(quads, dtype=float).reshape(-1, 4, 2) * scale
    for q, side in zip(quads, hinges, strict=False):
        if side not in _SIDE:
            continue
        a, b = _SIDE[side]
        centre = q.mean(axis=0)
        pa, pb = q[a] + 0.06 * (centre - q[a]), q[b] + 0.06 * (centre - q[b])
        p0, p1 = tuple(map(int, np.round(pa))), tuple(map(int, np.round(pb)))
        cv2.line(panel, p0, p1, HINGE, 5, cv2.LINE_AA)
    for hb in handles:
        for x0, y0, x1, y1 in np.asarray(hb, dtype=float).reshape(-1, 4) * scale:
            p0 = (int(round(x0)), int(round(y0)))
            p1 = (max(int(round(x1)) - 1, p0[0]), max(int(round(y1)) - 1, p0[1]))
            cv2.rectangle(panel, p0, p1, HANDLE, -1)
            cv2.rectangle(panel, p0, p1, (0, 0, 0), 1)


#: the front quads an image was segmented on
FRONT = (230, 30, 200)


def draw_quads(panel: np.ndarray, quads: Sequence[np.ndarray], scale: float = 1.0) -> None:
    """Outline front quads (image pixels times ``scale``), numbered when there are several."""
    for k, q in enumerate(quads):
        pts = np.round(np.asarray(q, dtype=float) * scale).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(panel, [pts], True, FRONT, 2, cv2.LINE_AA)
        if len(quads) > 1:
            x, y = pts[0, 0]
            cv2.putText(panel, str(k), (int(x) + 4, int(y) + 16), FONT, 0.5, FRONT, 1, cv2.LINE_AA)


def overlay(
    rgb: np.ndarray,
    gt_boxes: np.ndarray,
    gt_labels: np.ndarray,
    pred_quads: np.ndarray,
    pred_labels: np.ndarray,
    pred_boxes: np.ndarray | None = None,
    pred_handles: Sequence[np.ndarray] = (),
    pred_hinges: Sequence[str] = (),
    front_quads: Sequence[np.ndarray | None] = (),
) -> np.ndarray:
    """Input | ground truth | prediction, in image pixels, under the image's score
    (:func:`image_score`: structure precision, recall, F1 and the labels right of the
    matched). True elements no prediction matches (misses) are outlined dashed red inside
    their box in the ground truth; predictions that match no true element (false
    positives) are crossed out red. ``pred_boxes``: the predictions' image boxes, which
    are matched (default: their quads' bounding boxes). ``pred_handles`` and
    ``pred_hinges`` (per prediction) are drawn in the prediction panel when given, the
    ``front_quads`` segmented (None: the whole image) on the input."""
    gt_boxes = np.asarray(gt_boxes, dtype=float).reshape(-1, 4)
    pred_quads = np.asarray(pred_quads, dtype=float).reshape(-1, 4, 2)
    boxes = _boxes_of(pred_quads) if pred_boxes is None else pred_boxes
    score = image_score(boxes, pred_labels, gt_boxes, gt_labels)
    gt_panel = draw_boxes(rgb, gt_boxes, gt_labels)
    mark_misses(gt_panel, gt_boxes, score.missed)
    pred_panel = draw_boxes(rgb, np.zeros((0, 4)), pred_labels, quads=pred_quads)
    mark_false_positives(pred_panel, pred_quads, score.false_pos)
    shown = rgb
    quads = [q for q in front_quads if q is not None]
    if quads:
        shown = np.ascontiguousarray(rgb.copy())
        draw_quads(shown, quads)
    robot = any(len(h) for h in pred_handles) or any(pred_hinges)
    if robot:
        draw_articulation(pred_panel, pred_quads, pred_handles, pred_hinges)
    keys = OVERLAY_KEYS + ROBOT_KEYS if robot else OVERLAY_KEYS
    pic = side_by_side(
        [shown, gt_panel, pred_panel],
        [
            "input" + (" + front" if quads else ""),
            f"ground truth ({len(gt_boxes)})",
            f"prediction ({len(pred_quads)})",
        ],
        footer=lambda w: legend(w, keys),
    )
    return np.vstack([label_strip(pic.shape[1], score.text), pic])


def _blend_outline(img: np.ndarray, box: np.ndarray, color: np.ndarray, alpha: float) -> None:
    """A 1 px box outline blended into the float image in place (opacity ``alpha``)."""
    h, w = img.shape[:2]
    x0, x1 = (int(np.clip(round(v), 0, w - 1)) for v in (box[0], box[2] - 1))
    y0, y1 = (int(np.clip(round(v), 0, h - 1)) for v in (box[1], box[3] - 1))
    for side in (
        img[y0, x0 : x1 + 1],
        img[y1, x0 : x1 + 1] if y1 != y0 else img[y1, 0:0],
        img[y0 + 1 : y1, x0],
        img[y0 + 1 : y1, x1] if x1 != x0 else img[0:0, x1],
    ):
        side *= 1.0 - alpha
        side += alpha * color


def pool_picture(
    front_rgb: np.ndarray,
    edges: np.ndarray,
    boxes: np.ndarray,
    scores: np.ndarray | None = None,
    gt_boxes: np.ndarray | None = None,
    max_boxes: int = 300,
) -> np.ndarray:
    """Edge map | the proposal pool over the front (greyed). At most ``max_boxes``
    proposals, the best by ``scores`` (the sampler's weight of the rectangle: its most
    likely label's probability x objectness; default: pool order), each a thin
    semi-transparent outline, so that overlapping proposals build up where many agree;
    coloured by rank among those drawn, dark violet (worst) to yellow (best), the best on
    top. True elements (front pixels, when known) just inside their boxes, solid magenta
    when some proposal of the whole pool matches them at IoU > 0.65, dashed when none
    does (no selection can find those). Its own legend."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    n = len(boxes)
    order = np.arange(n) if scores is None else np.argsort(-np.asarray(scores), kind="stable")
    shown = order[:max_boxes][::-1]  # worst first, so that the best end on top
    e = (np.clip(edges, 0, 1) * 255).astype(np.uint8)
    gray = cv2.cvtColor(np.ascontiguousarray(front_rgb), cv2.COLOR_RGB2GRAY)
    canvas = np.repeat((gray * 0.35 + 25)[..., None], 3, axis=2).astype(np.float32)
    for k, (i, c) in enumerate(zip(shown, _ramp(len(shown)), strict=True)):
        t = k / max(len(shown) - 1, 1)
        _blend_outline(canvas, boxes[i], c, 0.15 + 0.6 * t)
    pool = np.clip(canvas, 0, 255).astype(np.uint8)
    title = f"proposals ({n})" if len(shown) == n else f"proposals: best {len(shown)} of {n}"
    keys: list[Key] = [("score: low .. high", (0, 0, 0), "ramp")]
    if gt_boxes is not None and len(gt_boxes):
        gt = np.asarray(gt_boxes, dtype=float).reshape(-1, 4)
        hit = ev.proposal_hit_mask(boxes, gt)
        for b, h in zip(gt, hit, strict=True):
            b = _inset(b, 3)  # inside the box: the proposals on its border stay visible
            if h:
                p0, p1 = np.round(b[:2]).astype(int), np.round(b[2:]).astype(int) - 1
                cv2.rectangle(pool, tuple(map(int, p0)), tuple(map(int, p1)), TRUTH, 2)
            else:
                dashed_rect(pool, b, TRUTH)
        title += f"; {int(hit.sum())} of {len(gt)} true found"
        keys += [("true, found by a proposal", TRUTH, "box"), ("true, by none", TRUTH, "dashed")]
    return side_by_side([e, pool], ["edge map", title], footer=lambda w: legend(w, keys))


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
