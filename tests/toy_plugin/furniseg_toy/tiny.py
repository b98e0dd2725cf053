"""Small real plugins (registered under ``tiny_*``) and small furniture pictures, so the
model and predict tests run in seconds and do not move when the real plugins are tuned.

The weighting plugin keeps every kind of learned state a model must save: a scikit-learn
estimator (pickled), arrays, numpy scalars, plain scalars, tuples and nested dicts.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from sklearn.linear_model import LogisticRegression

from furniseg.core import registry as R
from furniseg.core.geometry import box_iou, xyxy_to_xywh
from furniseg.core.interfaces import (
    Augmenter,
    EdgeDetector,
    LineDetector,
    Optimizer,
    Plugin,
    Proposer,
    WeightingModel,
)
from furniseg.core.types import (
    LABELS,
    EdgeMap,
    Front,
    Lines,
    ProposalPool,
    Sample,
    Selection,
    WeightedPool,
)


def _register(reg: R.Registry, name: str):
    def deco(cls: type) -> type:
        if name in reg._items:  # imported twice under different module names: keep the first
            return reg._items[name]
        return reg.register(name)(cls)

    return deco


@_register(R.EDGES, "tiny_grad")
class TinyGradient(EdgeDetector):
    """Sobel magnitude scaled by the 99th percentile seen in training."""

    def __init__(self, threshold: float = 0.3, fail_flat: bool = False) -> None:
        self.threshold = threshold
        self.fail_flat = fail_flat  # a stand-in for a plugin bug, for the exit-code-1 test

    def fit(self, fronts: Sequence[Front]) -> TinyGradient:
        mags = [np.percentile(_grad(f.gray), 99) for f in fronts] or [255.0]
        self.scale_ = float(max(np.mean(mags), 1.0))
        return self

    def detect(self, front: Front) -> EdgeMap:
        if self.fail_flat and front.gray.std() < 1:
            raise RuntimeError("flat picture")
        g = _grad(front.gray) / getattr(self, "scale_", 255.0)
        s = np.clip(g, 0, 1).astype(np.float32)
        return EdgeMap(strength=s, binary=s > self.threshold)


def _grad(gray: np.ndarray) -> np.ndarray:
    g = gray.astype(np.float32)
    return np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0), cv2.Sobel(g, cv2.CV_32F, 0, 1))


@_register(R.LINES, "tiny_proj")
class TinyProjection(LineDetector):
    """Rows/columns where many pixels are edges, plus the front's borders."""

    def __init__(self, fraction: float = 0.25) -> None:
        self.fraction = fraction

    def detect(self, front: Front, edges: EdgeMap) -> Lines:
        b = edges.binary
        if not b.any():  # no edges, no lines: the pool stays empty
            return Lines(np.zeros(0), np.zeros(0))
        return Lines(
            self._peaks(b.mean(axis=1), front.height), self._peaks(b.mean(axis=0), front.width)
        )

    def _peaks(self, prof: np.ndarray, n: int) -> np.ndarray:
        idx = np.flatnonzero(prof > self.fraction)
        groups = np.split(idx, np.flatnonzero(np.diff(idx) > 2) + 1) if len(idx) else []
        lines = [0.0, float(n)] + [float(g.mean()) + 0.5 for g in groups if len(g)]
        lines = np.unique(np.round(lines, 1))
        keep = [lines[0]]
        for v in lines[1:]:
            if v - keep[-1] > 4:
                keep.append(v)
        return np.asarray(keep, dtype=np.float64)


@_register(R.PROPOSER, "tiny_cells")
class TinyCells(Proposer):
    """Boxes spanning one or two consecutive line gaps in each direction."""

    def __init__(self, span: int = 2, max_boxes: int = 300) -> None:
        self.span = span
        self.max_boxes = max_boxes

    def propose(self, front: Front, edges: EdgeMap, lines: Lines) -> ProposalPool:
        hs, vs = lines.horizontal, lines.vertical
        boxes = [
            [vs[i], hs[j], vs[i + a], hs[j + b]]
            for i in range(len(vs))
            for j in range(len(hs))
            for a in range(1, self.span + 1)
            for b in range(1, self.span + 1)
            if i + a < len(vs) and j + b < len(hs)
        ]
        arr = np.asarray(boxes[: self.max_boxes], dtype=np.float64).reshape(-1, 4)
        return ProposalPool(arr, n_initial=len(arr))


@_register(R.AUGMENT, "tiny_keep")
class TinyKeep(Augmenter):
    def augment(self, front: Front, edges: EdgeMap, pool: ProposalPool) -> ProposalPool:
        return pool


def features(front: Front, boxes: np.ndarray, use_depth: bool) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    w = np.maximum(b[:, 2] - b[:, 0], 1e-3)
    h = np.maximum(b[:, 3] - b[:, 1], 1e-3)
    cols = [np.log(w / h), w * h / front.area]
    if use_depth:
        d = front.depth
        med = float(np.median(d[d > 0])) if d is not None and (d > 0).any() else 1.0
        inside = []
        for x0, y0, x1, y1 in b:
            patch = d[int(y0) : max(int(y1), int(y0) + 1), int(x0) : max(int(x1), int(x0) + 1)]
            v = patch[patch > 0]
            inside.append(float(np.median(v)) - med if v.size else 0.0)
        cols.append(np.asarray(inside))
    return np.stack(cols, axis=1)


@_register(R.WEIGHTING, "tiny_logreg")
class TinyLogReg(WeightingModel):
    """Logistic regression on (log aspect, relative area[, depth offset])."""

    def __init__(self, use_depth: bool = False, c: float = 1.0) -> None:
        self.use_depth = use_depth
        self.c = c

    def fit(self, fronts: Sequence[Front]) -> TinyLogReg:
        x = [features(f, f.gt_boxes, self.use_depth) for f in fronts if len(f.gt_boxes)]
        y = [f.gt_labels for f in fronts if len(f.gt_boxes)]
        x = np.concatenate(x) if x else np.zeros((0, 2 + self.use_depth))
        y = np.concatenate(y) if y else np.zeros(0, dtype=np.int64)
        counts = np.bincount(y, minlength=3)
        self.prior_ = (counts + 1.0) / (counts.sum() + 3.0)
        self.n_fit_ = int(len(y))
        self.mean_area_ = np.float64(x[:, 1].mean()) if len(x) else np.float64(0.0)
        self.classes_ = tuple(int(c) for c in np.unique(y))
        self.info_ = {"counts": counts, "names": list(LABELS), "nested": {"ok": True}}
        self.model_ = (
            LogisticRegression(C=self.c, max_iter=500).fit(x, y) if len(self.classes_) > 1 else None
        )
        return self

    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        probs = np.full((len(boxes), 3), 1 / 3)
        if getattr(self, "model_", None) is not None and len(boxes):
            p = self.model_.predict_proba(features(front, boxes, self.use_depth))
            probs = np.full((len(boxes), 3), 1e-3)
            probs[:, self.model_.classes_] = p
            probs /= probs.sum(axis=1, keepdims=True)
        return WeightedPool(boxes, probs, (front.height, front.width))


@_register(R.ENERGY, "tiny_size")
class TinySize(Plugin):
    def __init__(self, per_element: float = 0.1) -> None:
        self.per_element = per_element

    def total(self, state: Any) -> float:
        return self.per_element * len(state)


@_register(R.MOVES, "tiny_noop")
class TinyNoop(Plugin):
    def __init__(self) -> None:
        pass


@_register(R.OPTIMIZER, "tiny_greedy")
class TinyGreedy(Optimizer):
    """Most probable entries first, skipping any that overlap a chosen one."""

    def __init__(self, min_prob: float = 0.4, max_iou: float = 0.05) -> None:
        self.min_prob = min_prob
        self.max_iou = max_iou

    def select(self, pool: WeightedPool, terms, moves, seed: int) -> Selection:
        chosen: list[int] = []
        best = pool.probs.max(axis=1) if len(pool) else np.zeros(0)
        for r in np.argsort(-best, kind="stable"):
            if best[r] < self.min_prob:
                break
            if chosen and box_iou(pool.boxes[r], pool.boxes[chosen]).max() > self.max_iou:
                continue
            chosen.append(int(r))
        rect = np.asarray(chosen, dtype=np.int64)
        entries = rect * 3 + (pool.probs[rect].argmax(axis=1) if len(rect) else 0)
        return Selection(
            entries=np.asarray(entries, dtype=np.int64),
            energy=0.0,
            confidence=best[rect] if len(rect) else np.zeros(0),
            info={"proposals_per_s": 1.0, "acceptance": 1.0},
        )


def tiny_cfg(use_depth: bool = False, long_side: int = 160, seed: int = 0) -> dict[str, Any]:
    return {
        "depth": {"enabled": use_depth},
        "front": {"name": "given", "long_side": long_side},
        "seed": seed,
        "edges": {"name": "tiny_grad"},
        "lines": {"name": "tiny_proj"},
        "proposer": {"name": "tiny_cells"},
        "augment": {"name": "tiny_keep"},
        "weighting": {"name": "tiny_logreg"},
        "objectness": {"name": "none"},
        "optimizer": {"name": "tiny_greedy"},
        "refine": {"name": "none"},
        "handles": {"name": "none"},
        "articulation": {"name": "none"},
        "energy": {"terms": {"tiny_size": {"weight": 1.0}}},
        "moves": {"kernels": {"tiny_noop": {"weight": 1.0}}},
    }


# --- pictures -----------------------------------------------------------------------------


def furniture(seed: int, h: int = 120, w: int = 160, quad: bool = True) -> Sample:
    """A front of 1-3 columns of doors, drawers and shelves on a plain wall, with depth."""
    rng = np.random.default_rng(seed)
    rgb = np.full((h, w, 3), rng.integers(150, 200, 3), np.uint8)
    depth = np.full((h, w), 3.0, np.float32)
    x0, y0 = int(w * rng.uniform(0.08, 0.15)), int(h * rng.uniform(0.08, 0.15))
    x1, y1 = int(w * rng.uniform(0.85, 0.92)), int(h * rng.uniform(0.85, 0.92))
    body = tuple(int(v) for v in rng.integers(60, 120, 3))
    cv2.rectangle(rgb, (x0, y0), (x1 - 1, y1 - 1), body, -1)
    depth[y0:y1, x0:x1] = 2.0
    boxes, labels = [], []
    xs = np.linspace(x0, x1, int(rng.integers(2, 4)) + 1).round()
    for c in range(len(xs) - 1):
        rows = int(rng.integers(1, 4))
        ys = np.linspace(y0, y1, rows + 1).round()
        for r in range(rows):
            b = [xs[c] + 1, ys[r] + 1, xs[c + 1] - 1, ys[r + 1] - 1]
            bw, bh = b[2] - b[0], b[3] - b[1]
            lab = 0 if bh > 1.2 * bw else int(rng.integers(1, 3))
            colour = (230, 230, 225) if lab != 2 else (25, 25, 30)
            cv2.rectangle(rgb, (int(b[0]), int(b[1])), (int(b[2]) - 1, int(b[3]) - 1), colour, -1)
            depth[int(b[1]) : int(b[3]), int(b[0]) : int(b[2])] = 2.25 if lab == 2 else 1.98
            boxes.append(b)
            labels.append(lab)
    rgb = np.clip(rgb.astype(np.int16) + rng.integers(-6, 7, rgb.shape), 0, 255).astype(np.uint8)
    q = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float) if quad else None
    return Sample(
        id=100 + seed,
        stem=f"img{seed:03d}",
        rgb=rgb,
        depth=depth,
        front_quad=q,
        boxes=np.asarray(boxes, float),
        labels=np.asarray(labels, np.int64),
    )


def write_dataset(root: Path, samples: Sequence[Sample], depth: bool = True) -> Path:
    """The dataset layout: rgb/<stem>.png, depth/<stem>.png (16-bit mm), annotations.json."""
    (root / "rgb").mkdir(parents=True, exist_ok=True)
    images, anns = [], []
    for s in samples:
        cv2.imwrite(str(root / "rgb" / f"{s.stem}.png"), cv2.cvtColor(s.rgb, cv2.COLOR_RGB2BGR))
        im = {"id": s.id, "file_name": f"rgb/{s.stem}.png", "width": s.width, "height": s.height}
        if depth and s.depth is not None:
            (root / "depth").mkdir(exist_ok=True)
            cv2.imwrite(
                str(root / "depth" / f"{s.stem}.png"), np.round(s.depth * 1000).astype(np.uint16)
            )
            im.update(depth_file=f"depth/{s.stem}.png", depth_scale=1000)
        if s.front_quad is not None:
            im["front_quad"] = np.asarray(s.front_quad).tolist()
        images.append(im)
        for b, lab in zip(xyxy_to_xywh(s.boxes), s.labels, strict=True):
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": s.id,
                    "category_id": int(lab) + 1,
                    "bbox": [float(v) for v in b],
                    "area": float(b[2] * b[3]),
                    "iscrowd": 0,
                }
            )
    cats = [{"id": i + 1, "name": n} for i, n in enumerate(LABELS)]
    (root / "annotations.json").write_text(
        json.dumps({"images": images, "annotations": anns, "categories": cats})
    )
    return root


def fitted(use_depth: bool = False, n: int = 10, **kw: Any):
    from furniseg.core.pipeline import Pipeline

    return Pipeline(tiny_cfg(use_depth=use_depth, **kw)).fit([furniture(i) for i in range(n)])
