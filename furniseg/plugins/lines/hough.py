"""``lines=hough``: horizontal and vertical lines of the edge map (paper §3.1.1).

The release runs ``cv2.HoughLines`` (ρ 0.5 px, θ 1°) and keeps lines whose two ends differ
by < 1.5 px. On a front of a few hundred pixels only θ = 0° and θ = 90° pass that test
(1° already moves the end by ~6 px), and at those angles the Hough accumulator is exactly
the column / row sum of the edge pixels. So this module votes with the projections
directly (same numbers, ~50x cheaper) and keeps the release's adaptive threshold: start at
``threshold_start`` votes, raise by ``threshold_step`` until at most ``max_lines``
horizontal plus vertical lines remain.

``score="run"`` (the default) votes with the longest gap-tolerant run of edge pixels
along the row or column instead of the total count: a short but straight border (a drawer
split inside one column) then outvotes a long row of scattered texture edges, which is
where plain Hough loses recall (measured in ``benchmarks/bench_proposals.py``).

``extra_layers``: the border between two same-coloured IEs often shows only as a thin gap
line (the edge map's ``ridge`` layer) or a few-mm depth step (``depth_binary``). Fused into
one map, such weak evidence loses the shared budget to texture and colour edges; voted on
its own layer with ``extra_max_lines`` lines of its own, it gets its strongest lines in.
A layer missing from the edge map (e.g. depth off) is skipped.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from furniseg.core.interfaces import LineDetector
from furniseg.core.registry import LINES
from furniseg.core.types import EdgeMap, Front, Lines


def longest_runs(mask: np.ndarray, max_gap: int) -> np.ndarray:
    """Per row of ``mask``: length of the longest run of True allowing gaps of up to
    ``max_gap`` False pixels (the gaps count towards the run's length)."""
    m = mask.astype(np.uint8)
    if max_gap > 0:
        # closing along the row bridges gaps of <= max_gap without moving the run's ends
        k = np.ones((1, max_gap + 1), np.uint8)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    h, w = m.shape
    padded = np.zeros((h, w + 2), np.int8)
    padded[:, 1:-1] = m
    d = np.diff(padded, axis=1)
    rows_s, cols_s = np.nonzero(d == 1)
    _, cols_e = np.nonzero(d == -1)
    out = np.zeros(h, dtype=np.int64)
    if rows_s.size:
        np.maximum.at(out, rows_s, cols_e - cols_s)
    return out


def _as_mask(layer: np.ndarray) -> np.ndarray:
    """A layer as votes: boolean as it is, a probability layer above 0.5."""
    return layer if layer.dtype == bool else layer >= 0.5


def select_lines(votes: np.ndarray, start: float, merge_tol: float, extent: float) -> np.ndarray:
    """``(2, n)`` positions (pixel centres) and votes of the lines with at least ``start``
    votes; near-duplicates within ``merge_tol`` dropped in favour of the stronger, and lines
    within ``merge_tol`` of the border dropped (the border is always added)."""
    pos = np.arange(votes.size, dtype=np.float64) + 0.5
    order = np.argsort(-votes, kind="stable")
    kept_pos: list[float] = []
    kept_votes: list[float] = []
    for i in order:
        v = votes[i]
        if v < start:
            break
        p = pos[i]
        if p <= merge_tol or p >= extent - merge_tol:
            continue
        if any(abs(p - q) <= merge_tol for q in kept_pos):
            continue
        kept_pos.append(p)
        kept_votes.append(float(v))
    return np.array([kept_pos, kept_votes], dtype=np.float64).reshape(2, -1)


@LINES.register("hough")
class HoughLines(LineDetector):
    """Axis-parallel lines with the release's adaptive vote threshold (see module doc)."""

    def __init__(
        self,
        threshold_start: float = 30.0,
        threshold_step: float = 10.0,
        max_lines: int = 40,
        merge_tol: float = 3.0,
        score: Literal["count", "run"] = "run",
        max_gap: int = 8,
        thickness: int = 1,
        layer: str = "",
        extra_layers: tuple[str, ...] = ("ridge", "depth_binary"),
        extra_max_lines: int = 12,
        extra_max_gap: int = -1,
    ) -> None:
        self.threshold_start = threshold_start
        self.threshold_step = threshold_step
        self.max_lines = max_lines
        self.merge_tol = merge_tol
        self.score = score
        self.max_gap = max_gap
        self.thickness = thickness
        self.layer = layer
        self.extra_layers = extra_layers
        self.extra_max_lines = extra_max_lines
        self.extra_max_gap = extra_max_gap

    def _votes(self, binary: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
        """Votes of horizontal lines (per row) and vertical lines (per column)."""
        m = binary.astype(np.uint8)
        t = self.thickness
        # a border wobbling by a pixel splits its votes between rows; a short dilation
        # across the line direction gathers them (t = 0 is the release's 1-px accumulator)
        mh = cv2.dilate(m, np.ones((2 * t + 1, 1), np.uint8)) if t > 0 else m
        mv = cv2.dilate(m, np.ones((1, 2 * t + 1), np.uint8)) if t > 0 else m
        if self.score == "count":
            return mh.sum(axis=1).astype(np.float64), mv.sum(axis=0).astype(np.float64)
        return (
            longest_runs(mh > 0, max_gap).astype(np.float64),
            longest_runs((mv > 0).T, max_gap).astype(np.float64),
        )

    def _adaptive(
        self, binary: np.ndarray, budget: int, max_gap: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The release's rule on one layer: ``(2, n)`` horizontal and vertical lines, the
        vote threshold raised until at most ``budget`` remain."""
        h, w = binary.shape
        # the border's own pixels would vote for lines at 0.5 px; they are added exactly
        inner = binary.copy()
        inner[[0, -1], :] = False
        inner[:, [0, -1]] = False
        vh, vv = self._votes(inner, max_gap)
        hs = select_lines(vh, self.threshold_start, self.merge_tol, h)
        vs = select_lines(vv, self.threshold_start, self.merge_tol, w)
        thr = float(self.threshold_start)
        step = max(float(self.threshold_step), 1e-6)
        while hs.shape[1] + vs.shape[1] > budget:
            thr += step
            hs = hs[:, hs[1] >= thr]
            vs = vs[:, vs[1] >= thr]
        return hs, vs

    def voting_masks(self, edges: EdgeMap) -> tuple[np.ndarray, list[np.ndarray]]:
        """The pixels the lines are voted from: the main map (``layer``, else the binary
        map) and each extra layer present in ``edges``, a probability layer read as
        ``>= 0.5``."""
        main = edges.layers.get(self.layer, edges.binary) if self.layer else edges.binary
        extra = []
        for name in self.extra_layers if self.extra_max_lines > 0 else ():
            layer = edges.layers.get(name)
            if layer is not None:
                extra.append(_as_mask(layer))
        return _as_mask(main), extra

    def detect(self, front: Front, edges: EdgeMap) -> Lines:
        binary, extra = self.voting_masks(edges)
        h, w = binary.shape
        hs, vs = self._adaptive(binary, self.max_lines, self.max_gap)
        extra_gap = self.max_gap if self.extra_max_gap < 0 else self.extra_max_gap
        ys, xs = list(hs[0]), list(vs[0])
        for mask in extra:
            eh, ev = self._adaptive(mask, self.extra_max_lines, extra_gap)
            # a line already found on the main map is not a new line
            ys += [p for p in eh[0] if min(abs(p - q) for q in ys + [0.0, h]) > self.merge_tol]
            xs += [p for p in ev[0] if min(abs(p - q) for q in xs + [0.0, w]) > self.merge_tol]
        ys_a = np.unique(np.concatenate([[0.0, float(h)], ys]))
        xs_a = np.unique(np.concatenate([[0.0, float(w)], xs]))
        return Lines(horizontal=ys_a, vertical=xs_a)
