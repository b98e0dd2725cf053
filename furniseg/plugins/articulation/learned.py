"""``articulation=learned``: each door's hinge side from a classifier over its layout.

Per door, features of what a robot sees: where its (detected) handle sits in it (centre
offset from the door's centre, normalised, the handle's aspect and size; "no handle" when
the handle stage found none), the door's aspect and size relative to the front, its
position in the front, and its neighbours: whether a door of similar height stands
directly beside it on the left/right (a pair hinges on its outer sides), whether any
element touches each side, and the handle offset of the door beside it. A random forest
(or gradient boosting) learns the hinge side (``HINGES``) from the training fronts' true
doors, with the handle stage's detections on their true boxes (``fit_detected``), so it
is trained on what it sees at test time. Drawers and shelves get "".
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from sklearn.ensemble import RandomForestClassifier

from furniseg.core.interfaces import Articulation
from furniseg.core.registry import ARTICULATION
from furniseg.core.types import HINGES, Front
from furniseg.ops.handles import HANDLE_FEATURES, depth_handle_cues, rgb_handle_cues
from furniseg.ops.trees import fit_boosting, flatten_boosting, raw_predict

N_DOOR_FEATURES = 9 + 7 + 4 * 4 + 1


def _handle_cols(door: np.ndarray, hb: np.ndarray) -> list[float]:
    """Offset (x, y) of the handle's centre from the door's, in door widths/heights, its
    log aspect and its size relative to the door; zeros and has=0 without a handle."""
    if hb is None or len(hb) == 0:
        return [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    dw, dh = max(door[2] - door[0], 1.0), max(door[3] - door[1], 1.0)
    hb = np.asarray(hb, dtype=np.float64).reshape(-1, 4)
    h = hb[0]  # the detector's best first
    hx = ((h[0] + h[2]) / 2 - (door[0] + door[2]) / 2) / dw
    hy = ((h[1] + h[3]) / 2 - (door[1] + door[3]) / 2) / dh
    hw, hh = max(h[2] - h[0], 1e-3), max(h[3] - h[1], 1e-3)
    return [1.0, hx, hy, float(np.log(hw / hh)), hw / dw, hh / dh, float(len(hb))]


def door_features(
    front_hw: tuple[int, int],
    boxes: np.ndarray,
    labels: np.ndarray,
    handles: Sequence[np.ndarray],
    tol: float = 0.03,
) -> tuple[np.ndarray, np.ndarray]:
    """(D,) indices of the doors among ``boxes`` and their (D, F) features."""
    fh, fw = front_hw
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    labels = np.asarray(labels)
    doors = np.flatnonzero(labels == 0)
    gap = tol * max(fh, fw)
    rows: list[list[float]] = []
    hcols = [
        _handle_cols(boxes[i], handles[i] if i < len(handles) else None) for i in range(len(boxes))
    ]
    for i in doors:
        b = boxes[i]
        dw, dh = max(b[2] - b[0], 1.0), max(b[3] - b[1], 1.0)
        side: dict[str, list[float]] = {}
        for name in ("left", "right", "top", "bottom"):
            best: list[float] = [0.0, 0.0, 0.0, 0.0]  # any element, door, height match, its hx
            for k in range(len(boxes)):
                if k == i:
                    continue
                o = boxes[k]
                if name in ("left", "right"):
                    near = abs(o[2] - b[0]) < gap if name == "left" else abs(o[0] - b[2]) < gap
                    ov = min(o[3], b[3]) - max(o[1], b[1])
                    share = ov / min(dh, max(o[3] - o[1], 1.0))
                    sim = 1.0 - abs((o[3] - o[1]) - dh) / dh
                else:
                    near = abs(o[3] - b[1]) < gap if name == "top" else abs(o[1] - b[3]) < gap
                    ov = min(o[2], b[2]) - max(o[0], b[0])
                    share = ov / min(dw, max(o[2] - o[0], 1.0))
                    sim = 1.0 - abs((o[2] - o[0]) - dw) / dw
                if not near or share < 0.5:
                    continue
                best[0] = 1.0
                if labels[k] == 0:
                    score = sim * (ov / max(dh if name in ("left", "right") else dw, 1.0))
                    if score > best[2]:
                        best[1], best[2] = 1.0, score
                        best[3] = hcols[k][1] if name in ("left", "right") else hcols[k][2]
            side[name] = best
        row = [
            float(np.log(dw / dh)),
            dw / fw,
            dh / fh,
            (b[0] + b[2]) / 2 / fw,
            (b[1] + b[3]) / 2 / fh,
            b[0] / fw,
            1 - b[2] / fw,
            b[1] / fh,
            1 - b[3] / fh,
            *hcols[i],
            *side["left"],
            *side["right"],
            *side["top"],
            *side["bottom"],
            side["left"][2] - side["right"][2],
        ]
        rows.append(row)
    feats = np.asarray(rows, dtype=np.float64).reshape(len(doors), N_DOOR_FEATURES)
    return doors, np.nan_to_num(feats)


@ARTICULATION.register("learned")
class LearnedArticulation(Articulation):
    def __init__(
        self,
        use_depth: bool = False,
        mass: bool = True,
        depth_mass: bool = False,
        model: Literal["forest", "boosting"] = "boosting",
        n_estimators: int = 100,
        learning_rate: float = 0.1,
        min_samples_leaf: int = 3,
        neighbour_tol: float = 0.03,
        seed: int = 0,
    ) -> None:
        self.use_depth = use_depth
        self.mass = mass
        self.depth_mass = depth_mass
        self.model = model
        self.n_estimators = n_estimators
        self.learning_rate = learning_rate
        self.min_samples_leaf = min_samples_leaf
        self.neighbour_tol = neighbour_tol
        self.seed = seed

    def _features(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray, handles: Sequence[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The doors and their features: layout and detected handles, and with ``mass`` the
        handle-mass layout in the door (left/right/top/bottom shares, ops.handles), a soft
        cue where the detector found no handle (visible hinges show in it too)."""
        doors, feats = door_features(
            (front.height, front.width), boxes, labels, handles, self.neighbour_tol
        )
        if not self.mass:
            return doors, feats
        db = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)[doors]
        extra = [
            rgb_handle_cues(front.gray, db) if len(db) else np.zeros((0, len(HANDLE_FEATURES)))
        ]
        if self.depth_mass and self.use_depth and front.depth is not None:
            extra.append(
                depth_handle_cues(front.depth, db)
                if len(db)
                else np.zeros((0, len(HANDLE_FEATURES)))
            )
        else:  # the same width with depth on or off
            extra.append(np.zeros((len(db), len(HANDLE_FEATURES))))
        return doors, np.column_stack([feats, *extra])

    def fit(self, fronts: Sequence[Front]) -> LearnedArticulation:
        """Without detections: learn from the annotated handles (a fallback only)."""
        handles = [
            [np.asarray(a.get("handles", np.zeros((0, 4)))).reshape(-1, 4) for a in f.gt_attrs]
            for f in fronts
        ]
        return self.fit_detected(fronts, handles)

    def fit_detected(
        self, fronts: Sequence[Front], handles: Sequence[list[np.ndarray]]
    ) -> LearnedArticulation:
        xs: list[np.ndarray] = []
        ys: list[int] = []
        for front, hs in zip(fronts, handles, strict=True):
            doors, feats = self._features(front, front.gt_boxes, front.gt_labels, hs)
            for d, row in zip(doors, feats, strict=True):
                attrs = front.gt_attrs[d] if d < len(front.gt_attrs) else {}
                hinge = attrs.get("hinge")
                if hinge in HINGES:
                    xs.append(row)
                    ys.append(HINGES.index(hinge))
        self.model_: Any = None
        self.trees_: dict[str, np.ndarray] | None = None
        self.classes_: np.ndarray = np.zeros(0, dtype=np.int64)
        self.default_: str = HINGES[int(np.bincount(ys).argmax())] if ys else HINGES[0]
        if len(set(ys)) >= 2:
            x, y = np.asarray(xs), np.asarray(ys)
            if self.model == "forest":
                clf: Any = RandomForestClassifier(
                    n_estimators=self.n_estimators,
                    min_samples_leaf=self.min_samples_leaf,
                    random_state=self.seed,
                    n_jobs=1,
                )
                self.model_ = clf.fit(x, y)
            else:
                self.model_ = fit_boosting(
                    x,
                    y,
                    max_iter=self.n_estimators,
                    learning_rate=self.learning_rate,
                    min_samples_leaf=self.min_samples_leaf,
                    max_depth=4,
                    early_stopping=False,
                    random_state=self.seed,
                )
                self.trees_ = flatten_boosting(self.model_)
            self.classes_ = np.asarray(self.model_.classes_, dtype=np.int64)
        return self

    def infer(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray, handles: list[np.ndarray]
    ) -> list[str]:
        out = ["" for _ in range(len(boxes))]
        if not (np.asarray(labels) == 0).any():
            return out
        doors, feats = self._features(front, boxes, labels, handles)
        if len(doors) == 0:
            return out
        model = getattr(self, "model_", None)
        if model is None:
            pred = [getattr(self, "default_", HINGES[0])] * len(doors)
        elif getattr(self, "trees_", None) is not None:
            raw = raw_predict(self.trees_, feats)
            if raw.shape[1] == 1:  # two classes: one score, for the second
                idx = (raw[:, 0] > 0).astype(int)
            else:
                idx = raw.argmax(axis=1)
            pred = [HINGES[int(self.classes_[k])] for k in idx]
        else:
            pred = [HINGES[int(k)] for k in model.predict(feats)]
        for d, p in zip(doors, pred, strict=True):
            out[int(d)] = p
        return out
