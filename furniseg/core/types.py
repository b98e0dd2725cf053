"""Typed values that flow one way through the pipeline.

sample -> front -> edge map -> lines -> proposal pool -> weighted pool -> selection -> elements

Conventions used everywhere in furniseg:

* A box is ``[x0, y0, x1, y1]`` in continuous pixel coordinates, float64; pixel ``(i, j)``
  (row i, column j) covers ``[j, j+1) x [i, i+1)``. ``area = (x1 - x0) * (y1 - y0)``.
  COCO's ``[x, y, w, h]`` is ``[x0, y0, x1 - x0, y1 - y0]``.
* Boxes of a set are an ``(N, 4)`` array; labels an ``(N,)`` int array of label indices
  ``0 = door, 1 = drawer, 2 = shelf`` (COCO category id = index + 1).
* Depth is float32 metres along the optical axis, ``0`` = no reading (never NaN).
* Stages after :class:`Front` work in the rectified front frame; only the pipeline maps
  the output back to image pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

LABELS: tuple[str, ...] = ("door", "drawer", "shelf")
N_LABELS = len(LABELS)
CATEGORY_IDS: tuple[int, ...] = (1, 2, 3)
MOTIONS: tuple[str, ...] = ("revolute", "prismatic", "none")  # door, drawer, shelf
HINGES: tuple[str, ...] = ("left", "right", "top", "bottom")


def empty_boxes() -> np.ndarray:
    return np.zeros((0, 4), dtype=np.float64)


def empty_labels() -> np.ndarray:
    return np.zeros((0,), dtype=np.int64)


@dataclass
class Sample:
    """One image of a dataset, in image pixels, as loaded from disk or generated."""

    id: int  # the dataset's own COCO image id
    stem: str  # file stem, unique within a dataset
    rgb: np.ndarray  # (H, W, 3) uint8, RGB order
    depth: np.ndarray | None = None  # (H, W) float32 metres, 0 = no reading
    front_quad: np.ndarray | None = None  # (4, 2) float TL TR BR BL; None = whole image
    boxes: np.ndarray = field(default_factory=empty_boxes)  # ground truth, image pixels
    labels: np.ndarray = field(default_factory=empty_labels)
    file_name: str = ""  # relative to the dataset root (empty for in-memory samples)
    meta: dict[str, Any] = field(default_factory=dict)  # generator parameters etc.
    # per true box, when the dataset records them (else empty): "handles" ((K, 4) image
    # boxes of its handles, knobs or grips), "motion" (MOTIONS) and, for doors, "hinge"
    # (HINGES: the side its axis is on, seen from the front)
    attrs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])


@dataclass
class Found:
    """What a front finder found in an image: the front quads (each (4, 2) image pixels,
    TL TR BR BL; largest first) and, when it found none it could trust, why (the whole
    image is then the front)."""

    quads: list[np.ndarray] = field(default_factory=list)
    note: str = ""


@dataclass
class Front:
    """The furniture's front face, rectified to an upright rectangle.

    ``H`` maps homogeneous image pixels to front pixels; ground truth (when known) is in
    front pixels. ``depth`` is None whenever depth is switched off, so no plugin can read it.
    """

    sample_id: int
    rgb: np.ndarray  # (h, w, 3) uint8
    depth: np.ndarray | None  # (h, w) float32 metres, 0 = no reading; None if depth is off
    H: np.ndarray  # (3, 3) image -> front homography
    gt_boxes: np.ndarray = field(default_factory=empty_boxes)
    gt_labels: np.ndarray = field(default_factory=empty_labels)
    # per true box, as ``Sample.attrs`` with its "handles" mapped to front pixels (empty
    # when the dataset records none)
    gt_attrs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    @property
    def area(self) -> float:
        return float(self.height * self.width)

    @property
    def gray(self) -> np.ndarray:
        import cv2

        return cv2.cvtColor(self.rgb, cv2.COLOR_RGB2GRAY)


@dataclass
class EdgeMap:
    """Edge evidence on the front frame.

    ``strength`` is the edge probability in [0, 1]; ``binary`` the edge pixels used by the
    acceptance test of rectangles. ``layers`` keeps named intermediate maps (``rgb``,
    ``depth``, ``canny``) for pictures and diagnostics.
    """

    strength: np.ndarray  # (h, w) float32 in [0, 1]
    binary: np.ndarray  # (h, w) bool
    layers: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class Lines:
    """Axis-parallel lines on the front frame: y of horizontal lines, x of vertical lines."""

    horizontal: np.ndarray  # (nh,) float64, sorted
    vertical: np.ndarray  # (nv,) float64, sorted


@dataclass
class ProposalPool:
    """Candidate rectangles (front pixels). ``n_initial`` leading boxes came from the
    proposer; the rest were added by augmentation (``origin`` says which step)."""

    boxes: np.ndarray  # (N, 4)
    n_initial: int
    origin: np.ndarray = field(default_factory=lambda: np.zeros((0,), dtype="<U8"))

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


@dataclass
class WeightedPool:
    """Rectangles with their label distribution p(l | r, I) (paper Eq. 1).

    The sampler moves over *entries* (rectangle, label): entry ``e`` is rectangle
    ``e // N_LABELS`` with label ``e % N_LABELS`` and weight ``probs[e // 3, e % 3]``.
    """

    boxes: np.ndarray  # (N, 4) front pixels
    probs: np.ndarray  # (N, 3) rows sum to 1
    front_size: tuple[int, int]  # (h, w) of the front frame
    factors: dict[str, np.ndarray] = field(default_factory=dict)  # per-factor (N, 3), diagnostics
    # (N,) in [0, 1]: how much the rectangle looks like one whole element (edge support on
    # its sides, no full-length line across it); None = all ones. Scales the entry weights.
    objectness: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def n_entries(self) -> int:
        return len(self) * N_LABELS

    @property
    def entry_boxes(self) -> np.ndarray:
        return np.repeat(self.boxes, N_LABELS, axis=0)

    @property
    def entry_labels(self) -> np.ndarray:
        return np.tile(np.arange(N_LABELS), len(self))

    @property
    def entry_weights(self) -> np.ndarray:
        return self.probs.reshape(-1)


@dataclass
class Selection:
    """The optimizer's answer: chosen entries of a :class:`WeightedPool`.

    ``confidence`` (optional, per element) is the share of late samples in which the
    element appears. ``info`` carries the energy trace, acceptance per move type,
    proposals per second and whatever else the optimizer reports.
    """

    entries: np.ndarray  # (K,) int entry indices
    energy: float
    confidence: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def rect_index(self) -> np.ndarray:
        return self.entries // N_LABELS

    @property
    def labels(self) -> np.ndarray:
        return self.entries % N_LABELS


@dataclass
class Elements:
    """Interaction elements of one image, in image pixels (the pipeline's output)."""

    sample_id: int
    boxes: np.ndarray  # (K, 4) axis-aligned boxes in image pixels
    labels: np.ndarray  # (K,)
    probs: np.ndarray  # (K, 3) label distribution of each element
    scores: np.ndarray  # (K,) probability of the chosen label
    quads: np.ndarray  # (K, 4, 2) the element's corners in image pixels
    front_boxes: np.ndarray  # (K, 4) in the rectified front frame
    confidence: np.ndarray | None = None
    # per element: its handles' boxes, (k, 4) in the front frame and in image pixels (the
    # axis-aligned bounds of the mapped box), and for doors the hinge side (HINGES; "" for
    # drawers and shelves); empty lists when the handles/articulation stages are off
    front_handles: list[np.ndarray] = field(default_factory=list)
    handles: list[np.ndarray] = field(default_factory=list)
    hinges: list[str] = field(default_factory=list)
    # (K,) which of the image's fronts (``Prediction.front_quads``) each element is on;
    # None: all on the one front
    front_index: np.ndarray | None = None

    @property
    def motions(self) -> list[str]:
        """Each element's joint type (MOTIONS): a door turns, a drawer slides, a shelf is fixed."""
        return [MOTIONS[int(k)] for k in self.labels]

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


@dataclass
class Prediction:
    """Everything ``Pipeline.predict`` produced for one sample, for evaluation and pictures."""

    elements: Elements
    front: Front
    edges: EdgeMap
    lines: Lines
    pool: ProposalPool
    weighted: WeightedPool
    selection: Selection
    timings: dict[str, float] = field(default_factory=dict)
    # every front segmented in the image: its quad (image pixels; None = the whole image)
    # and its rectified front (``front`` is the first); the finder's note, if any
    front_quads: list[np.ndarray | None] = field(default_factory=list)
    fronts: list[Front] = field(default_factory=list)
    front_note: str = ""
    # the elements in 3D (camera frame; metres with depth), a
    # ``furniseg.core.metric.FrontGeometry`` set by ``Pipeline.predict`` (types sit below metric)
    geometry: Any = None
