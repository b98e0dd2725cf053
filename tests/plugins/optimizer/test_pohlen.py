"""optimizer=pohlen (the 2016 baseline [26]): bounds on K, pruning, fixed-K chains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from furniseg.core.energy import EnergyContext, grid_pool
from furniseg.core.pipeline import build_components
from furniseg.core.registry import ENERGY, OPTIMIZER, init_parameters
from furniseg.core.types import N_LABELS, WeightedPool
from furniseg.plugins.optimizer import pohlen_chain
from furniseg.plugins.optimizer.pohlen import ChainAnswer, fixed_labels, most_modular
from furniseg.plugins.optimizer.pohlen_bounds import (
    cover_number,
    modular_flags,
    packing_number,
    prune,
)

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf"
FRONT = (200, 300)  # (h, w): a 2 x 3 grid of 100 x 100 cells


def terms_of(preset: str) -> list:
    node = yaml.safe_load((CONF / "energy" / f"{preset}.yaml").read_text())["terms"]
    return build_components(node, ENERGY, "energy.terms")


def cells() -> list[list[float]]:
    return [
        [100.0 * c, 100.0 * r, 100.0 * (c + 1), 100.0 * (r + 1)] for r in range(2) for c in range(3)
    ]


def unions() -> list[list[float]]:
    """Every rectangle made of whole cells but the single cells: 12 of them."""
    out = []
    for r0 in range(2):
        for r1 in range(r0 + 1, 3):
            for c0 in range(3):
                for c1 in range(c0 + 1, 4):
                    if (r1 - r0, c1 - c0) != (1, 1):
                        out.append([100.0 * c0, 100.0 * r0, 100.0 * c1, 100.0 * r1])
    return out


def ctx_of(boxes: list[list[float]]) -> EnergyContext:
    b = np.array(boxes, dtype=np.float64)
    return EnergyContext.from_pool(WeightedPool(b, np.full((len(b), 3), 1 / 3), FRONT))


def test_packing_number_of_a_grid_with_all_its_unions_is_the_cell_count():
    boxes = unions() + cells()  # unions first: a largest-first greedy would pick them
    ctx = ctx_of(boxes)
    k, idx = packing_number(ctx.ratio, ctx.areas, 0.15, iterations=20, seed=0)
    assert k == 6
    assert sorted(idx.tolist()) == list(range(len(unions()), len(boxes)))


def test_packing_respects_the_overlap_threshold():
    a, b = [0.0, 0.0, 100.0, 100.0], [90.0, 0.0, 190.0, 100.0]  # overlap 10% of the smaller
    ctx = ctx_of([a, b])
    assert packing_number(ctx.ratio, ctx.areas, 0.15)[0] == 2
    assert packing_number(ctx.ratio, ctx.areas, 0.05)[0] == 1


@pytest.mark.parametrize(
    ("boxes", "fraction", "expected"),
    [
        (cells(), 0.9, 6),  # five cells cover 5/6 < 0.9
        (cells(), 0.8, 5),
        (cells() + [[0, 0, 300, 100], [0, 100, 300, 200]], 0.9, 2),  # the two rows
        (cells() + unions(), 0.9, 1),  # the whole front is a hypothesis
    ],
)
def test_cover_number_on_hand_made_pools(boxes, fraction, expected):
    ctx = ctx_of(boxes)
    k, covers, share = cover_number(ctx.ratio, ctx.inter, ctx.areas, ctx.omega, 6, fraction)
    assert k == expected
    assert share[k] >= fraction
    assert len(covers[k]) == k


def test_cover_falls_back_to_the_best_reachable_coverage():
    ctx = ctx_of(cells()[:3])  # the top row only: at most half of the front
    k, _, share = cover_number(ctx.ratio, ctx.inter, ctx.areas, ctx.omega, 3, 0.9)
    assert max(share.values()) == pytest.approx(0.5)
    assert k == 3  # 0.9 x 0.5 needs all three cells


def test_pruning_keeps_what_it_should():
    boxes = np.array(
        [
            [0, 0, 100, 100],  # 0 packing A, modular (B has the same size)
            [200, 0, 300, 100],  # 1 packing B, modular
            [0, 200, 300, 260],  # 2 packing C, not modular (no partner within 30 px)
            [10, 0, 110, 100],  # 3 IoU 0.82 with A: kept (>= 0.8)
            [0, 0, 150, 100],  # 4 IoU 0.67 with A: dropped (A is modular)
            [0, 200, 300, 300],  # 5 IoU 0.60 with C: kept (>= 0.45)
            [0, 200, 100, 260],  # 6 IoU 0.33 with C: dropped
            [120, 120, 180, 180],  # 7 touches nothing: dropped
        ],
        dtype=np.float64,
    )
    packing = np.array([0, 1, 2])
    assert modular_flags(boxes[packing], 30.0).tolist() == [True, True, False]
    assert prune(boxes, packing, 0.45, 0.8, 30.0).tolist() == [0, 1, 2, 3, 5]
    # a looser modular threshold lets A's wider variant through
    assert prune(boxes, packing, 0.45, 0.6, 30.0).tolist() == [0, 1, 2, 3, 4, 5]


def build(**params) -> object:
    return OPTIMIZER.build({"name": "pohlen", "alpha": 0.8, "steps_per_temp": 200, **params})


@pytest.mark.parametrize("k", [1, 3, 5, 9])
def test_fixed_k_returns_exactly_k_elements_with_argmax_labels(k):
    pool, _ = grid_pool(3, seed=1)
    sel = build(fixed_k=k).select(pool, terms_of("full"), [], seed=0)
    rects = sel.entries // N_LABELS
    assert len(sel.entries) == k and len(set(rects.tolist())) == k
    assert (sel.entries % N_LABELS == pool.probs[rects].argmax(axis=1)).all()
    assert sel.info["ks"] == [k]


def test_finds_a_clean_grid_and_reports_what_the_pipeline_logs():
    pool, truth = grid_pool(0, seed=2)  # lines of the true grid only: pool = cells + unions
    sel = build().select(pool, terms_of("full"), [], seed=0)
    assert sorted(sel.entries.tolist()) == truth.tolist()
    info = sel.info
    for key in ("trace", "acceptance", "acceptance_by_move", "proposals", "proposals_per_s",
                "seconds", "k_bounds", "energy_by_k"):  # fmt: skip
        assert key in info
    lo, hi = info["k_bounds"]
    assert lo <= info["chosen_k"] <= hi and hi == 6
    assert set(info["energy_by_k"]) == set(range(lo, hi + 1))
    n_temps = len(info["temperatures"])
    assert info["proposals"] == (hi - lo + 1) * n_temps * 200 == len(info["trace"]) * 200
    assert set(info["acceptance_by_move"]) == {"exchange"}


def test_seeded_and_reproducible():
    pool, _ = grid_pool(3, seed=4)
    a = build().select(pool, terms_of("full"), [], seed=5)
    b = build().select(pool, terms_of("full"), [], seed=5)
    assert np.array_equal(a.entries, b.entries) and np.array_equal(a.info["trace"], b.info["trace"])


def test_compiled_chain_is_the_reference_chain_draw_for_draw():
    pool, _ = grid_pool(3, seed=3)
    ctx = EnergyContext.from_pool(pool)
    labels = fixed_labels(pool)
    temps = np.geomspace(1.0, 0.01, 8)
    for start in ([0, 7, 20], list(range(len(pool) - 2))):  # rejection and scan draws
        fast = pohlen_chain.run_fast(ctx, terms_of("full"), labels, temps, 100, 11, start)
        ref = pohlen_chain.run_reference(ctx, terms_of("full"), labels, temps, 100, 11, start)
        assert fast.best_entries == ref.best_entries and fast.accepted == ref.accepted
        assert np.allclose(fast.trace, ref.trace)


def test_most_modular_order():
    def ans(k, feasible=True, share=1.0, spread=0.0, energy=0.0):
        return ChainAnswer(k, [], energy, feasible, share, spread)

    assert most_modular([ans(3, share=0.5), ans(4, share=1.0, spread=0.1)]) == 1
    assert most_modular([ans(3, feasible=False, share=1.0), ans(4, share=0.0)]) == 1
    assert most_modular([ans(3, spread=0.2), ans(4, spread=0.1)]) == 1
    assert most_modular([ans(3, energy=1.0), ans(4, energy=-1.0)]) == 1


def test_labels_use_the_depth_free_factor_when_the_weighting_gives_one():
    probs = np.array([[0.6, 0.3, 0.1], [0.2, 0.7, 0.1]])
    no_depth = np.array([[0.1, 0.1, 0.8], [0.2, 0.7, 0.1]])
    pool = WeightedPool(np.array([[0, 0, 10, 10], [10, 0, 20, 10.0]]), probs, (10, 20))
    assert fixed_labels(pool).tolist() == [0, 1]
    pool.factors["no_depth"] = no_depth
    assert fixed_labels(pool).tolist() == [2, 1]


def test_yaml_keys_are_parameters_and_the_pipeline_builds_it():
    from furniseg.app.config import compose
    from furniseg.core.pipeline import Pipeline

    cfg = yaml.safe_load((CONF / "optimizer" / "pohlen.yaml").read_text())
    cls = OPTIMIZER.get(cfg.pop("name"))
    assert set(cfg) <= set(init_parameters(cls))
    pipe = Pipeline(compose(["+energy=full", "optimizer=pohlen"]))
    assert type(pipe.optimizer) is cls and pipe.optimizer.fixed_k is None


def test_frozen_stop_is_shared_with_rjmcmc_and_reference_equals_compiled():
    from furniseg.core import sampler

    pool, _ = grid_pool(3, seed=3)
    ctx = EnergyContext.from_pool(pool)
    labels = fixed_labels(pool)
    temps = sampler.Schedule(1.0, 0.001, 0.8, 100).temperatures()
    start = [0, 7, 20]
    full = pohlen_chain.run_fast(ctx, terms_of("full"), labels, temps, 100, 11, start)
    fast = pohlen_chain.run_fast(ctx, terms_of("full"), labels, temps, 100, 11, start, 3)
    ref = pohlen_chain.run_reference(ctx, terms_of("full"), labels, temps, 100, 11, start, 3)
    assert full.temps_run == len(temps) and 3 <= fast.temps_run < len(temps)
    assert ref.temps_run == fast.temps_run and ref.accepted == fast.accepted
    assert ref.best_entries == fast.best_entries and np.allclose(ref.trace, fast.trace)
    assert fast.proposals == fast.temps_run * 100
    assert build(patience=4).schedule() == sampler.Schedule(1.0, 0.001, 0.8, 200, 4)
    rj = OPTIMIZER.build({"name": "rjmcmc", "alpha": 0.8, "steps_per_temp": 200, "patience": 4})
    assert rj.schedule() == build(patience=4).schedule()
