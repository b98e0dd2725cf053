"""optimizer=pohlen: the packing number over the confident hypotheses (``confidence``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from furniseg.core.energy import EnergyContext
from furniseg.core.pipeline import build_components
from furniseg.core.registry import ENERGY, OPTIMIZER
from furniseg.core.types import N_LABELS, WeightedPool
from furniseg.plugins.optimizer.pohlen_bounds import confident_set

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf"
FRONT = (200, 300)  # (h, w): a 2 x 3 grid of 100 x 100 cells


def cells() -> list[list[float]]:
    return [[100.0 * c, 100.0 * r, 100.0 * (c + 1), 100.0 * (r + 1)]
            for r in range(2) for c in range(3)]  # fmt: skip


def halves() -> list[list[float]]:
    """Each cell split into a left and a right half: 12 fragments, pairwise compatible."""
    out = []
    for x0, y0, x1, y1 in cells():
        out += [[x0, y0, x0 + 50.0, y1], [x0 + 50.0, y0, x1, y1]]
    return out


def fragment_pool(fragment_objectness: float | None) -> WeightedPool:
    """Cells (objectness 0.95) and their halves (the given objectness); None = no stage."""
    boxes = np.array(halves() + cells(), dtype=np.float64)
    probs = np.tile([0.8, 0.1, 0.1], (len(boxes), 1))
    pool = WeightedPool(boxes, probs, FRONT)
    if fragment_objectness is not None:
        pool.objectness = np.r_[np.full(12, fragment_objectness), np.full(6, 0.95)]
    return pool


def build(**params) -> object:
    return OPTIMIZER.build({"name": "pohlen", "alpha": 0.8, "steps_per_temp": 200, **params})


def test_confident_set_thresholds_the_best_entry_weight_and_is_never_empty():
    w = np.array([[0.5, 0.3, 0.2], [0.1, 0.05, 0.05], [0.2, 0.3, 0.1]])
    assert confident_set(w, 0.3).tolist() == [0, 2]
    assert confident_set(w, 0.35).tolist() == [0]
    assert confident_set(w, 0.0).tolist() == [0, 1, 2]
    assert confident_set(w, 0.9).tolist() == [0]  # none reaches it: the best one
    assert confident_set(np.zeros((0, 3)), 0.3).tolist() == []


def test_packing_counts_confident_elements_not_fragments():
    ctx = EnergyContext.from_pool(fragment_pool(0.05))
    # shape only: the 12 halves are the largest compatible set
    _, k_hi0, packing0, *_, n0 = build(confidence=0.0).bounds(ctx)
    assert k_hi0 == 12 and sorted(packing0.tolist()) == list(range(12)) and n0 == 18
    # over the confident hypotheses (w = 0.8 x 0.95 for cells, 0.8 x 0.05 for halves)
    k_lo, k_hi, packing, keep, _, n_conf = build(confidence=0.3).bounds(ctx)
    assert n_conf == 6 and k_hi == 6
    assert sorted(packing.tolist()) == list(range(12, 18))
    assert k_lo == 6  # five cells cover 5/6 < 0.9 of the front
    # pruning runs over the whole pool: a half has IoU 0.5 < 0.8 with its (modular) cell
    assert keep.tolist() == list(range(12, 18))


def test_without_an_objectness_stage_the_default_keeps_every_rectangle():
    """p(l | r, I) alone has a maximum >= 1/3, so confidence 0.3 is the shape-only bound."""
    ctx = EnergyContext.from_pool(fragment_pool(None))
    *_, n_conf = build().bounds(ctx)
    assert build().confidence <= 1 / 3 and n_conf == 18
    assert build().bounds(ctx)[1] == 12


@pytest.mark.parametrize("seed", [0, 1])
def test_select_finds_the_cells_when_fragments_are_not_confident(seed):
    node = yaml.safe_load((CONF / "energy" / "full.yaml").read_text())["terms"]
    terms = build_components(node, ENERGY, "energy.terms")
    sel = build().select(fragment_pool(0.05), terms, [], seed=seed)
    assert sel.info["k_bounds"] == (6, 6) and sel.info["confident_size"] == 6
    assert sorted((sel.entries // N_LABELS).tolist()) == list(range(12, 18))
    assert (sel.entries % N_LABELS == 0).all()  # argmax label: door


def test_shape_only_bounds_select_the_fragments():
    """The failure the confident set removes, in miniature: counted by shape alone, the
    halves outnumber the cells, and the most modular answer is made of fragments."""
    node = yaml.safe_load((CONF / "energy" / "full.yaml").read_text())["terms"]
    terms = build_components(node, ENERGY, "energy.terms")
    sel = build(confidence=0.0).select(fragment_pool(0.05), terms, [], seed=0)
    assert sel.info["k_bounds"][1] == 12 and sel.info["chosen_k"] >= 11
    assert (sel.entries // N_LABELS < 12).all()
