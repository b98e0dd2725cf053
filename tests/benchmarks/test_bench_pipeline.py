"""bench_pipeline.error_kinds: what each false positive and each miss of a selection is (the
benchmark's --errors); merge_split_change: what each energy term says of splitting a merge."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_pipeline import error_kinds, merge_split_change  # noqa: E402

from furniseg.app.config import compose  # noqa: E402
from furniseg.core.energy import EnergyContext, State, total_energy  # noqa: E402
from furniseg.core.pipeline import build_components  # noqa: E402
from furniseg.core.registry import ENERGY  # noqa: E402
from furniseg.core.types import N_LABELS, WeightedPool  # noqa: E402

# a stack of two drawers, a door beside it, a shelf below
GT = np.array(
    [
        [0.0, 0.0, 100.0, 50.0],  # 0: drawer
        [0.0, 50.0, 100.0, 100.0],  # 1: drawer
        [100.0, 0.0, 200.0, 100.0],  # 2: door
        [0.0, 100.0, 200.0, 160.0],  # 3: shelf
    ]
)


def test_each_error_gets_its_kind_and_its_elements():
    boxes = np.array(
        [
            [0.0, 0.0, 100.0, 100.0],  # both drawers as one: a merge
            [100.0, 0.0, 150.0, 100.0],  # the door's left half: a fragment
            [0.0, 100.0, 200.0, 160.0],  # the shelf, right
        ]
    )
    fp, fn, which, missed = error_kinds(boxes, GT)
    assert fp == {"merge": 1, "fragment": 1, "shifted": 0, "duplicate": 0, "other": 0}
    assert which == [("merge", 0, [0, 1]), ("fragment", 1, [2])]
    assert fn == {"merged": 2, "fragmented": 1, "shifted": 0, "uncovered": 0}
    assert missed == [("merged", 0), ("merged", 1), ("fragmented", 2)]


def test_shifted_uncovered_and_duplicates():
    """(A box mostly inside one element is a fragment before it is a duplicate or shifted.)"""
    boxes = np.array(
        [
            [0.0, 0.0, 100.0, 50.0],  # drawer 0, right
            [0.0, 0.0, 100.0, 70.0],  # a looser copy of it (IoU 0.71): a duplicate
            [0.0, 60.0, 100.0, 110.0],  # drawer 1 moved down 10 px: IoU 0.67, a match
            [130.0, 10.0, 230.0, 110.0],  # the door moved 30 px right, 10 down: IoU 0.46
        ]
    )
    fp, fn, which, missed = error_kinds(boxes, GT)
    assert fp["duplicate"] == 1 and fp["shifted"] == 1 and sum(fp.values()) == 2
    assert missed == [("shifted", 2), ("uncovered", 3)]
    assert fn["shifted"] == 1 and fn["uncovered"] == 1
    # nothing selected: every element uncovered; no truth: every box "other"
    _, fn0, _, missed0 = error_kinds(np.zeros((0, 4)), GT)
    assert fn0["uncovered"] == 4 and [k for k, _ in missed0] == ["uncovered"] * 4
    fp1, _, _, missed1 = error_kinds(boxes, np.zeros((0, 4)))
    assert fp1["other"] == 4 and missed1 == []


def test_merge_split_change_is_the_energy_difference_term_by_term():
    """A state holding the two drawers as one box and the door; the parts replace the merge.
    With the parts weighted higher than the merge, the weight term prefers the parts."""
    boxes = np.r_[GT, [[0.0, 0.0, 100.0, 100.0]]]  # 4: the merge of 0 and 1
    probs = np.full((5, N_LABELS), 0.05)
    probs[[0, 1], 1] = 0.9  # drawers
    probs[2, 0] = 0.9  # door
    probs[3, 2] = 0.9  # shelf
    probs[4, 1] = 0.3  # the merge, a poor drawer
    pool = WeightedPool(boxes=boxes, probs=probs, front_size=(160, 200))
    terms = build_components(
        compose(["+energy=full"])["energy"]["terms"], ENERGY, "energy.terms", use_depth=True
    )
    ctx = EnergyContext.from_pool(pool)
    entries = np.array([4 * N_LABELS + 1, 2 * N_LABELS + 0])
    d = merge_split_change(ctx, terms, entries, 0, [0, 1], probs)
    after = State(ctx, [2 * N_LABELS + 0, 0 * N_LABELS + 1, 1 * N_LABELS + 1])
    before = State(ctx, [int(e) for e in entries])
    expect = total_energy(ctx, after, terms) - total_energy(ctx, before, terms)
    assert len(d) == len(terms) and sum(d) == pytest.approx(expect, abs=1e-9)
    by = {t.key: v for t, v in zip(terms, d, strict=True)}
    assert by["weight"] < 0 and sum(d) < 0
    # a part already in the state is not added twice
    both = np.array([4 * N_LABELS + 1, 0 * N_LABELS + 1])
    d2 = merge_split_change(ctx, terms, both, 0, [0, 1], probs)
    two = State(ctx, [0 * N_LABELS + 1, 1 * N_LABELS + 1])
    ref = total_energy(ctx, two, terms) - total_energy(
        ctx, State(ctx, [int(e) for e in both]), terms
    )
    assert sum(d2) == pytest.approx(ref, abs=1e-9)
