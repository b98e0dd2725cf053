"""Objectness scales the entry weights the energy reads, on both sampler paths alike."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core import sampler
from furniseg.core.energy import EnergyContext, State, best_entry, random_pool, total_energy
from furniseg.core.errors import ConfigError
from furniseg.core.registry import ENERGY, MOVES


def test_context_weights_are_probs_times_objectness():
    pool = random_pool(30, seed=0)
    base = EnergyContext.from_pool(pool)
    assert np.array_equal(base.probs, pool.probs)
    obj = np.random.default_rng(1).uniform(0, 1, len(pool))
    pool.objectness = obj
    ctx = EnergyContext.from_pool(pool)
    assert np.allclose(ctx.probs, pool.probs * obj[:, None])
    assert ctx.weight(7) == pytest.approx(pool.probs[2, 1] * obj[2])
    assert best_entry(pool) == int(np.argmax(ctx.probs.reshape(-1)))


def test_weight_term_prefers_the_objectlike_rectangle():
    pool = random_pool(2, seed=0)
    pool.probs = np.array([[0.9, 0.05, 0.05], [0.9, 0.05, 0.05]])
    pool.objectness = np.array([1.0, 0.2])
    ctx = EnergyContext.from_pool(pool)
    w = ENERGY.build({"name": "weight"})
    assert w.total(ctx, State(ctx, [0])) < w.total(ctx, State(ctx, [3]))


def test_summed_weight_term_adds_an_element_only_above_the_offset():
    pool = random_pool(3, seed=0)
    pool.probs = np.array([[0.9, 0.05, 0.05], [0.3, 0.4, 0.3], [0.2, 0.2, 0.6]])
    ctx = EnergyContext.from_pool(pool)
    w = ENERGY.build({"name": "weight", "form": "sum", "offset": 0.5})
    one = w.total(ctx, State(ctx, [0]))
    assert one == pytest.approx(0.5 - 0.9)
    assert w.total(ctx, State(ctx, [0, 4])) > one  # rectangle 1 as drawer: 0.4 < offset
    assert w.total(ctx, State(ctx, [0, 8])) < one  # rectangle 2 as shelf: 0.6 > offset
    mean = ENERGY.build({"name": "weight"})
    # the paper's mean form cannot say no: a 0.4-weight element lowers a poor state's mean
    assert mean.total(ctx, State(ctx, [6])) > mean.total(ctx, State(ctx, [6, 4]))
    with pytest.raises(ConfigError, match=r"form: expected one of 'mean', 'sum', got 'median'"):
        ENERGY.build({"name": "weight", "form": "median"})


@pytest.mark.parametrize("form", ["mean", "sum"])
def test_fast_and_reference_chains_agree_with_objectness(form):
    pool = random_pool(150, seed=4)
    pool.objectness = np.random.default_rng(4).uniform(0, 1, len(pool))
    ctx = EnergyContext.from_pool(pool, max_elements=20)
    terms = []
    for name, params in (("cover", {}), ("overlap", {}), ("weight", {"form": form}),
                         ("state_size", {})):  # fmt: skip
        terms.append(ENERGY.build({"name": name, **params}))
    moves = []
    for name, params, wt in (("exchange", {"p_relabel": 0.25}, 0.78), ("birth", {}, 0.2),
                             ("death", {}, 0.02)):  # fmt: skip
        m = MOVES.build({"name": name, **params})
        m.weight = wt
        moves.append(m)
    temps = sampler.Schedule(2.0, 0.01, 0.7, 300).temperatures()
    fast = sampler.run_fast(ctx, terms, moves, temps, 300, 3, [0])
    ref = sampler.run_reference(ctx, terms, moves, temps, 300, 3, [0])
    assert fast.final_entries == ref.final_entries
    assert np.allclose(fast.trace, ref.trace, atol=1e-9)
    assert fast.best_energy == pytest.approx(
        total_energy(ctx, State(ctx, fast.best_entries), terms), abs=1e-9
    )
