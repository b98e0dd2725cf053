"""bench_proposals.miss_causes: why a true box has no proposal (the benchmark's --misses)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_proposals import miss_causes, side_evidence  # noqa: E402

from furniseg.core.types import Lines  # noqa: E402

GT = np.array([[20.0, 10.0, 80.0, 60.0]])
NO_POOL = np.zeros((0, 4))
# lines on the top, bottom and left sides; none near the right side (x = 80)
LINES = Lines(horizontal=np.array([0.0, 10.0, 60.0, 100.0]), vertical=np.array([0.0, 20.0, 100.0]))


def test_side_evidence_reads_the_middle_of_a_side_within_tol():
    mask = np.zeros((100, 100), bool)
    mask[15:55, 82] = True  # 2 px right of the right side, along its whole middle
    assert side_evidence(mask, GT[0], 3) == 1.0
    assert side_evidence(mask, GT[0], 3, tol=1.0) == 0.0
    assert side_evidence(mask, GT[0], 0) == 0.0  # the top side has none
    half = np.zeros((100, 100), bool)
    half[15:35, 80] = True
    assert 0.4 < side_evidence(half, GT[0], 3) < 0.6


def test_a_side_without_line_counts_as_no_edge_only_without_evidence():
    assert miss_causes(GT, NO_POOL, LINES) == {"no line on 1 side": 1}
    bare = np.zeros((100, 100), bool)
    assert miss_causes(GT, NO_POOL, LINES, bare) == {
        "no line on 1 side": 1,
        "no line, no edge on a side": 1,
    }
    seen = bare.copy()
    seen[10:60, 80] = True  # an edge the line detector could have voted on
    assert miss_causes(GT, NO_POOL, LINES, seen) == {"no line on 1 side": 1}
    # a hit is no miss; four lines and no box is its own cause
    assert miss_causes(GT, GT.copy(), LINES, bare) == {}
    four = Lines(horizontal=LINES.horizontal, vertical=np.array([0.0, 20.0, 80.0, 100.0]))
    assert miss_causes(GT, NO_POOL, four, bare) == {"lines, no box": 1}
