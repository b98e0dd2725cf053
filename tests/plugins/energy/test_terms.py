"""Each energy term prefers what the paper says it should."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from furniseg.core.energy import EnergyContext, State
from furniseg.core.modularity import leaf_clusters
from furniseg.core.registry import ENERGY, init_parameters
from furniseg.core.types import WeightedPool

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf" / "energy"

# a 100 x 200 front: two halves (0, 1), a band overlapping both (2), a small corner box (3),
# a near-copy of half 0 shifted a little (4), two drawers of the same shape (5, 6) and one
# door-shaped box (7) of the same height
BOXES = np.array([
    [0, 0, 100, 100], [100, 0, 200, 100], [50, 0, 150, 100], [0, 0, 20, 20],
    [5, 0, 105, 100], [0, 0, 60, 30], [60, 0, 120, 30], [0, 30, 65, 60],
], dtype=float)  # fmt: skip
PROBS = np.array([[0.8, 0.1, 0.1]] * 4 + [[0.2, 0.7, 0.1]] * 4)


@pytest.fixture(scope="module")
def ctx() -> EnergyContext:
    return EnergyContext.from_pool(WeightedPool(boxes=BOXES, probs=PROBS, front_size=(100, 200)))


def term(name: str, **params):
    return ENERGY.build({"name": name, **params})


def e(ctx, t, *entries) -> float:
    return t.total(ctx, State(ctx, list(entries)))


def test_cover_prefers_full_coverage(ctx):
    t = term("cover")
    assert e(ctx, t, 0, 3) == pytest.approx(0.0)  # both halves: the whole front
    assert e(ctx, t, 0) == pytest.approx(0.5)
    assert e(ctx, t, 0) < e(ctx, t, 9)  # half the front beats a corner
    paper = term("cover", overlap_factor=1.0)  # union by inclusion-exclusion
    assert e(ctx, paper, 0, 6) == pytest.approx(1 - (20000 - 10000 + 5000 - 5000) / 20000 - 0.25)


def test_overlap_penalises_overlap_and_the_hard_threshold(ctx):
    t = term("overlap")
    assert e(ctx, t, 0, 3) == 0.0
    soft = term("overlap", hard_penalty=0.0)
    # halves 0 and 2 overlap by half of the smaller area: 0.5 / (0.15 * 1)
    assert e(ctx, soft, 0, 6) == pytest.approx(0.5 / 0.15)
    assert e(ctx, t, 0, 6) == pytest.approx(0.5 / 0.15 + 1000.0)
    # half 0 shifted by 5 px overlaps it by 0.95 (hard), half 1 by 0.05 (soft only)
    assert 1000 < e(ctx, t, 3, 12, 0) < 1001 + 1.0 / (0.15 * 3) * 1.0
    assert e(ctx, t, 0) == 0.0  # one element: no pairs


def test_weight_prefers_likely_labels(ctx):
    t = term("weight")
    assert e(ctx, t, 0) == pytest.approx(0.2)  # door label of a door
    assert e(ctx, t, 1) == pytest.approx(0.9)
    assert e(ctx, t, 0, 4) == pytest.approx((0.2 + 0.9) / 2)


def test_state_size_prefers_more_elements(ctx):
    t = term("state_size")
    assert e(ctx, t, 0, 3) < e(ctx, t, 0)
    assert e(ctx, t, 0) == pytest.approx(-0.1 + 0.25)
    paper = term("state_size", divisor=None, single_penalty=0.0)
    assert e(ctx, paper, 0, 3) == pytest.approx(-2 / 8)


def test_state_size_negative_divisor_costs_each_element_but_still_avoids_one(ctx):
    t = term("state_size", divisor=-100.0)  # the configured full energy
    assert e(ctx, t, 0, 3) == pytest.approx(2 / 100)
    assert e(ctx, t, 0, 3, 6) > e(ctx, t, 0, 3)  # one more element costs 0.01
    assert e(ctx, t, 0) == pytest.approx(1 / 100 + 0.25)  # K = 1 still penalised
    assert e(ctx, t, 0) > e(ctx, t, 0, 3)


def test_modularity_tree_groups_same_shapes_transitively():
    w = np.array([60.0, 60.0, 65.0, 200.0, 72.0])
    h = np.array([30.0, 30.0, 30.0, 30.0, 30.0])
    assert leaf_clusters(w, h, 10.0) == [[0, 1, 2, 4], [3]]  # 60-65-72 chain
    assert leaf_clusters(w, h, 5.0) == [[0, 1, 2], [3], [4]]
    assert leaf_clusters(w, h + np.array([0, 0, 0, 0, 20.0]), 10.0) == [[0, 1, 2], [3], [4]]


def test_label_smoothing_prefers_equal_labels_among_siblings(ctx):
    t = term("label_smoothing", tol=10.0)
    drawers_same = e(ctx, t, 16, 19)  # rects 5, 6 (siblings) both drawers
    drawers_mixed = e(ctx, t, 16, 18)  # one drawer, one door
    assert drawers_same == 0.0 and drawers_mixed == pytest.approx(1.0)
    assert e(ctx, t, 0, 10) == 0.0  # a half and the corner box: not siblings, labels free
    assert e(ctx, t, 0, 4) == pytest.approx(1.0)  # the two halves are siblings
    assert e(ctx, t, 16, 21, 9) == pytest.approx(0.5)  # M = 2 clusters, one all mixed


def test_layout_variance_prefers_equal_shapes(ctx):
    t = term("layout_variance", tol=10.0, scale="px")
    assert e(ctx, t, 16, 19) == 0.0  # two identical drawers
    # drawer 60x30 and box 65x30 are siblings: (2.5^2 * 2) over one cluster
    assert e(ctx, t, 16, 22) == pytest.approx(12.5)
    front = term("layout_variance", tol=10.0)
    assert e(ctx, front, 16, 22) == pytest.approx(2 * (2.5 / 200) ** 2)
    assert e(ctx, t, 0, 16) == 0.0  # not siblings


@pytest.mark.parametrize("preset", sorted(p.stem for p in CONF.glob("*.yaml")))
def test_preset_keys_are_parameters(preset):
    cfg = yaml.safe_load((CONF / f"{preset}.yaml").read_text())
    assert set(cfg) == {"terms"}
    for key, params in cfg["terms"].items():
        params = dict(params)
        params.pop("weight", None)
        cls = ENERGY.get(params.pop("name", key))
        assert set(params) <= set(init_parameters(cls)), (preset, key)
