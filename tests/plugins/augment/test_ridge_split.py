"""Split along a thin gap line that a step-edge map does not show (ops/images.py)."""

from __future__ import annotations

import numpy as np

from furniseg.core.evaluation import proposal_hits
from furniseg.core.types import EdgeMap, Front, ProposalPool
from furniseg.ops.images import ridge_mask
from furniseg.plugins.augment.split_merge import SplitMerge


def _two_doors() -> Front:
    rng = np.random.default_rng(0)
    img = np.full((200, 300, 3), 150.0) + rng.normal(0, 2, (200, 300, 3))
    img[:, 149:151] = 90.0  # the 2-px gap between two same-coloured doors
    gt = np.array([[0.0, 0.0, 150.0, 200.0], [150.0, 0.0, 300.0, 200.0]])
    return Front(0, np.clip(img, 0, 255).astype(np.uint8), None, np.eye(3), gt, np.zeros(2, int))


def test_ridge_mask_marks_the_gap_and_not_the_flat_surface() -> None:
    f = _two_doors()
    m = ridge_mask(f.gray, 2.0, 5.0)
    assert m[20:180, 147:153].any(axis=1).mean() > 0.9
    assert m[:, :140].mean() < 0.01


def test_split_ridge_finds_both_doors_where_the_edge_map_is_blank() -> None:
    f = _two_doors()
    binary = np.zeros((200, 300), bool)  # the step-edge detector saw nothing inside
    binary[[0, -1], :] = binary[:, [0, -1]] = True
    em = EdgeMap(strength=binary.astype(np.float32), binary=binary)
    pool = ProposalPool(
        boxes=np.array([[0.0, 0.0, 300.0, 200.0]]), n_initial=1, origin=np.array(["front"])
    )
    assert proposal_hits(SplitMerge(split_ridge=False).augment(f, em, pool).boxes, f.gt_boxes) == 0
    assert proposal_hits(SplitMerge(split_ridge=True).augment(f, em, pool).boxes, f.gt_boxes) == 2
