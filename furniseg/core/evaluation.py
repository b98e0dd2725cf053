"""Evaluation as in the paper (§4): pure functions on boxes and labels.

An IE is detected when a prediction matches it one-to-one with IoU > 0.65. The matching is
an optimal assignment that first maximises the number of matches, then their total IoU
(not greedy). Label accuracy is measured over detected IEs only, by true class (a class
with true IEs of which none was detected scores 0 and counts in the mean); the combined
score is ``structure/recall x mean label accuracy`` (reproduces the paper's
RGB-D row: 0.799 x mean(0.993, 0.962, 0.988) = 0.78).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from furniseg.core.geometry import box_iou
from furniseg.core.metric import FrontGeometry, joint, plane_of
from furniseg.core.types import LABELS, MOTIONS, N_LABELS

IOU_THRESHOLD = 0.65


def match(
    pred_boxes: np.ndarray, gt_boxes: np.ndarray, thr: float = IOU_THRESHOLD
) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one matches (pred_idx, gt_idx) with IoU > thr, as many as possible."""
    iou = box_iou(pred_boxes, gt_boxes)
    if iou.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    ok = iou > thr
    # a match is worth more than any IoU gain, so the count is maximised first
    score = np.where(ok, 1000.0 + iou, 0.0)
    r, c = linear_sum_assignment(-score)
    keep = ok[r, c]
    return r[keep].astype(np.int64), c[keep].astype(np.int64)


def proposal_hit_mask(
    pool_boxes: np.ndarray, gt_boxes: np.ndarray, thr: float = IOU_THRESHOLD
) -> np.ndarray:
    """Per true IE: is it matched by at least one proposal (IoU > thr)."""
    if len(gt_boxes) == 0 or len(pool_boxes) == 0:
        return np.zeros(len(gt_boxes), dtype=bool)
    return (box_iou(gt_boxes, pool_boxes) > thr).any(axis=1)


def proposal_hits(pool_boxes: np.ndarray, gt_boxes: np.ndarray, thr: float = IOU_THRESHOLD) -> int:
    """How many true IEs are matched by at least one proposal (IoU > thr)."""
    return int(proposal_hit_mask(pool_boxes, gt_boxes, thr).sum())


@dataclass
class Counts:
    """Additive counts over images; metrics are computed from the sums."""

    n_pred: int = 0
    n_gt: int = 0
    tp: int = 0
    confusion: np.ndarray = field(
        default_factory=lambda: np.zeros((N_LABELS, N_LABELS), dtype=np.int64)
    )
    oracle_confusion: np.ndarray = field(
        default_factory=lambda: np.zeros((N_LABELS, N_LABELS), dtype=np.int64)
    )
    # true elements by class, found or not: a class that is there and never found counts
    gt_per_class: np.ndarray = field(default_factory=lambda: np.zeros(N_LABELS, dtype=np.int64))
    prop_initial_hits: int = 0
    prop_hits: int = 0
    pool_sizes: list[int] = field(default_factory=list)
    edge_tp_pred: int = 0  # predicted edge pixels near a true border
    edge_pred: int = 0
    edge_tp_gt: int = 0  # true border pixels near a predicted edge
    edge_gt: int = 0
    # robot output (docs/reference.md), over correctly found elements whose annotation
    # records it: handles one to one at IoU > 0.5, true handles holding a predicted centre,
    # hinge sides of found doors, motion types, corner and axis errors
    handle_elements: int = 0
    handle_pred: int = 0
    handle_gt: int = 0
    handle_tp: int = 0
    handle_centre_hits: int = 0
    hinge_n: int = 0
    hinge_ok: int = 0
    motion_n: int = 0
    motion_ok: int = 0
    corner_err_mm: list[float] = field(default_factory=list)
    axis_err_deg: list[float] = field(default_factory=list)
    # per image whose front was found (not given) and whose dataset has a front quad: the
    # best IoU of a found quad with it
    front_iou: list[float] = field(default_factory=list)

    def __iadd__(self, other: Counts) -> Counts:
        for name in (
            "n_pred",
            "n_gt",
            "tp",
            "prop_initial_hits",
            "prop_hits",
            "edge_tp_pred",
            "edge_pred",
            "edge_tp_gt",
            "edge_gt",
            "handle_elements",
            "handle_pred",
            "handle_gt",
            "handle_tp",
            "handle_centre_hits",
            "hinge_n",
            "hinge_ok",
            "motion_n",
            "motion_ok",
        ):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.confusion = self.confusion + other.confusion
        self.gt_per_class = self.gt_per_class + other.gt_per_class
        self.oracle_confusion = self.oracle_confusion + other.oracle_confusion
        self.pool_sizes = self.pool_sizes + other.pool_sizes
        self.corner_err_mm = self.corner_err_mm + other.corner_err_mm
        self.axis_err_deg = self.axis_err_deg + other.axis_err_deg
        self.front_iou = self.front_iou + other.front_iou
        return self


def evaluate_image(
    pred_boxes: np.ndarray,
    pred_labels: np.ndarray,
    gt_boxes: np.ndarray,
    gt_labels: np.ndarray,
    thr: float = IOU_THRESHOLD,
) -> Counts:
    """Structure and label counts of one image (boxes in one common frame)."""
    pi, gi = match(pred_boxes, gt_boxes, thr)
    c = Counts(n_pred=len(pred_boxes), n_gt=len(gt_boxes), tp=len(pi))
    c.gt_per_class = np.bincount(
        np.asarray(gt_labels, dtype=np.int64).ravel(), minlength=N_LABELS
    ).astype(np.int64)[:N_LABELS]
    np.add.at(
        c.confusion,
        (np.asarray(gt_labels, dtype=np.int64)[gi], np.asarray(pred_labels, dtype=np.int64)[pi]),
        1,
    )
    return c


HANDLE_IOU = 0.5


def robot_counts(
    pairs: tuple[np.ndarray, np.ndarray],
    pred_labels: np.ndarray,
    pred_handles: list[np.ndarray],
    pred_hinges: list[str],
    gt_labels: np.ndarray,
    gt_attrs: list[dict],
    geometry: FrontGeometry | None = None,
) -> Counts:
    """Robot-output counts of one image over its correctly found elements ``pairs`` =
    (predicted index, true index) from :func:`match`: handles (image boxes), hinge sides
    of doors found as doors, motion types and, when ``geometry`` is metric and the truth has
    ``corners`` (metres), corner errors and the angle between the predicted and true joint
    axes (doors whose hinge side is right, drawers). Only what the annotations record is
    counted, so a dataset without these fields gives no robot metrics rather than zeros."""
    c = Counts()
    if not gt_attrs:
        return c
    for p, g in zip(*pairs, strict=True):
        a = gt_attrs[g]
        if "handles" in a:
            true = np.asarray(a["handles"], dtype=np.float64).reshape(-1, 4)
            pred = (
                np.asarray(pred_handles[p], dtype=np.float64).reshape(-1, 4)
                if p < len(pred_handles)
                else np.zeros((0, 4))
            )
            c.handle_elements += 1
            c.handle_gt += len(true)
            c.handle_pred += len(pred)
            c.handle_tp += len(match(pred, true, HANDLE_IOU)[0])
            if len(pred) and len(true):
                cx, cy = (pred[:, 0] + pred[:, 2]) / 2, (pred[:, 1] + pred[:, 3]) / 2
                inside = (
                    (cx[None] >= true[:, :1])
                    & (cx[None] <= true[:, 2:3])
                    & (cy[None] >= true[:, 1:2])
                    & (cy[None] <= true[:, 3:4])
                )
                c.handle_centre_hits += int(inside.any(axis=1).sum())
        pl, gl = int(pred_labels[p]), int(gt_labels[g])
        hinge_right = False
        if a.get("hinge") and gl == 0 and pl == 0:
            c.hinge_n += 1
            hinge_right = p < len(pred_hinges) and pred_hinges[p] == a["hinge"]
            c.hinge_ok += hinge_right
        if a.get("motion"):
            c.motion_n += 1
            c.motion_ok += MOTIONS[pl] == a["motion"]
        if geometry is None or not geometry.plane.metric or a.get("corners") is None:
            continue
        true_c = np.asarray(a["corners"], dtype=np.float64).reshape(4, 3)
        err = np.linalg.norm(geometry.corners[p] - true_c, axis=1) * 1000.0
        c.corner_err_mm += [float(v) for v in err]
        j = geometry.joints[p]
        if j is None or MOTIONS[pl] != a.get("motion") or (gl == 0 and not hinge_right):
            continue
        if j.kind not in ("revolute", "prismatic"):
            continue
        truth = joint(true_c, j.kind, plane_of(true_c), a.get("hinge"))
        cos = float(np.clip(np.dot(truth.axis, j.axis), -1.0, 1.0))
        c.axis_err_deg.append(float(np.degrees(np.arccos(cos))))
    return c


def oracle_counts(true_labels: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Confusion (true x predicted) of a weighting model's argmax on the true rectangles."""
    conf = np.zeros((N_LABELS, N_LABELS), dtype=np.int64)
    np.add.at(
        conf, (np.asarray(true_labels, dtype=np.int64), np.asarray(predicted, dtype=np.int64)), 1
    )
    return conf


def border_mask(gt_boxes: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """1-px borders of the boxes, rasterised on an (h, w) grid."""
    h, w = shape
    m = np.zeros((h, w), dtype=np.uint8)
    for x0, y0, x1, y1 in np.asarray(gt_boxes).reshape(-1, 4):
        p0 = (int(np.clip(round(x0), 0, w - 1)), int(np.clip(round(y0), 0, h - 1)))
        p1 = (int(np.clip(round(x1) - 1, 0, w - 1)), int(np.clip(round(y1) - 1, 0, h - 1)))
        cv2.rectangle(m, p0, p1, 1, 1)
    return m.astype(bool)


def edge_counts(binary: np.ndarray, gt_boxes: np.ndarray, tol: int = 2) -> Counts:
    """Counts for the edge F-measure at ``tol`` px: precision over predicted edge pixels,
    recall over true border pixels, each within ``tol`` (chessboard) of the other."""
    gt = border_mask(gt_boxes, binary.shape)
    k = np.ones((2 * tol + 1, 2 * tol + 1), np.uint8)
    near_gt = cv2.dilate(gt.astype(np.uint8), k).astype(bool)
    near_pred = cv2.dilate(binary.astype(np.uint8), k).astype(bool)
    return Counts(
        edge_tp_pred=int((binary & near_gt).sum()),
        edge_pred=int(binary.sum()),
        edge_tp_gt=int((gt & near_pred).sum()),
        edge_gt=int(gt.sum()),
    )


def edge_f1(binary: np.ndarray, gt_boxes: np.ndarray, tol: int = 2) -> float:
    return _edge_f1(edge_counts(binary, gt_boxes, tol))


def _edge_f1(c: Counts) -> float:
    p = c.edge_tp_pred / c.edge_pred if c.edge_pred else 0.0
    r = c.edge_tp_gt / c.edge_gt if c.edge_gt else 0.0
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def _ratio(num: int, den: int, empty: float) -> float:
    return num / den if den else empty


def metrics(c: Counts) -> dict[str, float]:
    """The metric keys (docs/reference.md) from summed counts. A class with true elements
    has a label accuracy, 0 when none of them was found, and counts in the mean; a class
    with no true element has none (left out, never logged as NaN)."""
    out: dict[str, float] = {}
    precision = _ratio(c.tp, c.n_pred, 1.0 if c.n_gt == 0 else 0.0)
    recall = _ratio(c.tp, c.n_gt, 1.0 if c.n_pred == 0 else 0.0)
    out["structure/precision"] = precision
    out["structure/recall"] = recall
    out["structure/f1"] = (
        2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    )
    accs = []
    for i, name in enumerate(LABELS):
        n = int(c.confusion[i].sum())
        if n or c.gt_per_class[i]:
            acc = float(c.confusion[i, i] / n) if n else 0.0
            out[f"label/acc_{name}"] = acc
            accs.append(acc)
        n = int(c.oracle_confusion[i].sum())
        if n:
            out[f"label/oracle_acc_{name}"] = float(c.oracle_confusion[i, i] / n)
    out["label/acc_mean"] = float(np.mean(accs)) if accs else 0.0
    out["segmentation/combined"] = recall * out["label/acc_mean"]
    if c.n_gt and c.pool_sizes:
        out["proposals/recall_initial"] = c.prop_initial_hits / c.n_gt
        out["proposals/recall"] = c.prop_hits / c.n_gt
    if c.pool_sizes:
        out["proposals/pool_size"] = float(np.mean(c.pool_sizes))
    if c.edge_gt:
        out["edges/f1"] = _edge_f1(c)
    if c.handle_elements:
        hp = _ratio(c.handle_tp, c.handle_pred, 1.0 if c.handle_gt == 0 else 0.0)
        hr = _ratio(c.handle_tp, c.handle_gt, 1.0 if c.handle_pred == 0 else 0.0)
        out["handles/precision"] = hp
        out["handles/recall"] = hr
        out["handles/f1"] = 2 * hp * hr / (hp + hr) if hp + hr > 0 else 0.0
        out["handles/center_hit"] = _ratio(c.handle_centre_hits, c.handle_gt, 1.0)
    if c.hinge_n:
        out["articulation/hinge_acc"] = c.hinge_ok / c.hinge_n
    if c.motion_n:
        out["articulation/motion_acc"] = c.motion_ok / c.motion_n
    if c.corner_err_mm:
        out["geometry/corner_err_mm"] = float(np.median(c.corner_err_mm))
    if c.axis_err_deg:
        out["geometry/axis_err_deg"] = float(np.median(c.axis_err_deg))
    if c.front_iou:
        out["front/iou"] = float(np.mean(c.front_iou))
    return out


def total(counts: Iterable[Counts]) -> Counts:
    acc = Counts()
    for c in counts:
        acc += c
    return acc
