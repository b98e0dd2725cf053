"""``proposer=line_pairs``: rectangles from two horizontal and two vertical lines (§3.1.1).

A hypothesis is accepted when every pixel of its border lies within chessboard distance
``rdt`` of an edge pixel (Pohlen et al. [26]; the release's RDT). The release samples
200,000 random line quadruples; with ~30 lines enumerating all of them is both exhaustive
and cheaper: a distance transform turns the test into "is the border inside the
near-edge mask", and per-line cumulative sums of that mask give each side's coverage in
O(1), so all quadruples are scored with a few array operations.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from furniseg.core.interfaces import Proposer
from furniseg.core.registry import PROPOSER
from furniseg.core.types import EdgeMap, Front, Lines, ProposalPool
from furniseg.ops.boxes import cluster_unique
from furniseg.ops.images import near_edge_mask


def _pairs(pos: np.ndarray, min_spacing: float, min_size: float) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(len(pos), k=1)
    d = pos[j] - pos[i]
    ok = (d >= min_spacing) & (d >= min_size)
    return i[ok], j[ok]


def side_coverage(near: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> dict[str, np.ndarray]:
    """Cumulative near-edge counts along each horizontal line's row (``rows``, shape
    (nh, w+1)) and each vertical line's column (``cols``, (nv, h+1)), plus the pixel index
    of each line."""
    h, w = near.shape
    ry = np.clip(np.floor(ys).astype(np.int64), 0, h - 1)
    cx = np.clip(np.floor(xs).astype(np.int64), 0, w - 1)
    nz = near.astype(np.int32)
    rows = np.zeros((len(ys), w + 1), np.int32)
    rows[:, 1:] = np.cumsum(nz[ry, :], axis=1)
    cols = np.zeros((len(xs), h + 1), np.int32)
    cols[:, 1:] = np.cumsum(nz[:, cx].T, axis=1)
    return {"rows": rows, "cols": cols, "ry": ry, "cx": cx}


def side_fractions(
    near: np.ndarray,
    ys: np.ndarray,
    xs: np.ndarray,
    hp: tuple[np.ndarray, np.ndarray],
    vp: tuple[np.ndarray, np.ndarray],
    cov: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """Near-edge fraction of the top, bottom, left and right side of every (horizontal
    pair, vertical pair) rectangle -> (4, n_hpairs, n_vpairs); 1.0 = the side is near.
    ``cov``: the lines' ``side_coverage``, when the caller already has it."""
    cov = side_coverage(near, ys, xs) if cov is None else cov
    rows, cols, ry, cx = cov["rows"], cov["cols"], cov["ry"], cov["cx"]
    top, bot = hp
    left, right = vp
    # border pixel spans: columns cx[left]..cx[right], rows ry[top]..ry[bot] (inclusive)
    c0, c1 = cx[left][None, :], cx[right][None, :] + 1
    r0, r1 = ry[top][:, None], ry[bot][:, None] + 1
    width = (c1 - c0).astype(np.float64)
    height = (r1 - r0).astype(np.float64)
    f_top = (rows[top][:, c1[0]] - rows[top][:, c0[0]]) / width
    f_bot = (rows[bot][:, c1[0]] - rows[bot][:, c0[0]]) / width
    f_left = (cols[left][:, r1[:, 0]] - cols[left][:, r0[:, 0]]).T / height
    f_right = (cols[right][:, r1[:, 0]] - cols[right][:, r0[:, 0]]).T / height
    return np.stack([f_top, f_bot, f_left, f_right])


def _crossing(
    cum: np.ndarray,
    pos: np.ndarray,
    idx: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray],
    spans: tuple[np.ndarray, np.ndarray],
    margin: float,
) -> np.ndarray:
    """For every (pair, span): the largest near-edge share, over the span, of a line
    strictly between the pair's two lines (more than ``margin`` px from both) ->
    (n_pairs, n_spans). ``cum`` are the lines' cumulative near-edge counts."""
    s0, s1 = idx[spans[0]], idx[spans[1]] + 1
    cover = (cum[:, s1] - cum[:, s0]) / np.maximum(s1 - s0, 1).astype(np.float64)
    lo, hi = pos[pairs[0]], pos[pairs[1]]
    out = np.zeros((len(lo), cover.shape[1]))
    for k, p in enumerate(pos):
        inside = (p > lo + margin) & (p < hi - margin)
        if inside.any():
            out[inside] = np.maximum(out[inside], cover[k])
    return out


def crossing_fraction(
    near: np.ndarray,
    ys: np.ndarray,
    xs: np.ndarray,
    hp: tuple[np.ndarray, np.ndarray],
    vp: tuple[np.ndarray, np.ndarray],
    margin: float,
    cov: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """How completely the rectangle's inside is cut by a line of its own: the largest
    near-edge share of a horizontal line across its width or a vertical line across its
    height -> (n_hpairs, n_vpairs). A union of two elements is cut by their shared border
    (near 1.0); a single element is not (objectness's "straddling", Alexe et al.).
    ``cov`` as in :func:`side_fractions`."""
    cov = side_coverage(near, ys, xs) if cov is None else cov
    across_h = _crossing(cov["rows"], ys, cov["cx"], hp, vp, margin)
    across_v = _crossing(cov["cols"], xs, cov["ry"], vp, hp, margin)
    return np.maximum(across_h, across_v.T)


@PROPOSER.register("line_pairs")
class LinePairs(Proposer):
    """Every line quadruple whose border is near edges (see module doc).

    ``min_size`` is a fraction of the front's longer side (0.064 x 500 px = the release's
    32 px), so the rule does not change with the front's resolution. ``min_border_fraction``
    < 1 accepts a rectangle when each side is at least that fraction near an edge (1.0 =
    the release's strict rule).

    ``max_proposals`` keeps the best-ranked rectangles. ``rank``: ``min`` orders them by
    their weakest side, then larger first (the former rule); ``mean`` by the mean of the
    four sides, then the weakest. ``cross_max`` > 0 puts rectangles cut through by one of
    their own interior lines (near-edge share >= ``cross_max`` across the whole
    rectangle: a union of elements, which the merge step proposes anyway) after all the
    others, so the cap drops unions before elements with one faint side.
    """

    def __init__(
        self,
        rdt: int = 4,
        min_spacing: float = 5.0,
        min_size: float = 0.064,
        min_border_fraction: float = 0.7,
        cluster_iou: float = 0.95,
        max_proposals: int = 700,
        accept_layers: tuple[str, ...] = ("ridge",),
        rank: Literal["min", "mean"] = "min",
        cross_max: float = 0.0,
    ) -> None:
        self.rdt = rdt
        self.min_spacing = min_spacing
        self.min_size = min_size
        self.min_border_fraction = min_border_fraction
        self.cluster_iou = cluster_iou
        self.max_proposals = max_proposals
        self.accept_layers = accept_layers
        self.rank = rank
        self.cross_max = cross_max

    def propose(self, front: Front, edges: EdgeMap, lines: Lines) -> ProposalPool:
        h, w = edges.binary.shape
        whole = np.array([[0.0, 0.0, float(w), float(h)]])
        ys = np.asarray(lines.horizontal, dtype=np.float64)
        xs = np.asarray(lines.vertical, dtype=np.float64)
        min_size = self.min_size * max(h, w)
        hp = _pairs(ys, self.min_spacing, min_size)
        vp = _pairs(xs, self.min_spacing, min_size)
        boxes = np.zeros((0, 4))
        if hp[0].size and vp[0].size:
            support = edges.binary
            for name in self.accept_layers:
                # a gap line between same-coloured IEs is their border's only evidence
                if name in edges.layers:
                    layer = edges.layers[name]
                    support = support | (layer if layer.dtype == bool else layer >= 0.5)
            near = near_edge_mask(support, self.rdt)
            cov = side_coverage(near, ys, xs)
            sides = side_fractions(near, ys, xs, hp, vp, cov)
            frac = sides.min(axis=0)
            a, b = np.nonzero(frac >= self.min_border_fraction - 1e-9)
            boxes = np.stack([xs[vp[0][b]], ys[hp[0][a]], xs[vp[1][b]], ys[hp[1][a]]], axis=1)
            score = frac[a, b]
            area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
            # best supported first: the cluster representative is the sharpest
            keys = [-area, -score] if self.rank == "min" else [-score, -sides.mean(axis=0)[a, b]]
            if self.cross_max > 0:
                cut = crossing_fraction(near, ys, xs, hp, vp, 2.0 * self.rdt, cov)[a, b]
                keys.append(cut >= self.cross_max)
            order = np.lexsort(keys)
            boxes = boxes[order]
        boxes = np.concatenate([whole, boxes])
        keep = cluster_unique(boxes, self.cluster_iou, self.max_proposals)
        boxes = boxes[keep]
        origin = np.array(["front"] + ["lines"] * (len(boxes) - 1), dtype="<U8")
        return ProposalPool(boxes=boxes, n_initial=len(boxes), origin=origin)
