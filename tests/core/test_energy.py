"""Every term x every move: delta equals the difference of totals; caches stay exact."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core.energy import EnergyContext, SplitMix64, State, random_pool
from furniseg.core.registry import ENERGY, MOVES

TERM_VARIANTS = [
    ("cover", {}),
    ("cover", {"overlap_factor": 1.0}),
    ("overlap", {}),
    ("overlap", {"hard_penalty": 0.0, "lambda_o": 0.3}),
    ("weight", {}),
    ("weight", {"form": "sum", "offset": 0.4}),  # conf/energy/full.yaml
    ("state_size", {}),
    ("state_size", {"divisor": None, "single_penalty": 0.0}),
    ("state_size", {"divisor": -100.0}),  # conf/energy/full.yaml: a cost per element
    ("label_smoothing", {"tol": 25.0}),
    ("layout_variance", {"tol": 25.0}),
    ("layout_variance", {"tol": 25.0, "scale": "tol"}),
]


def build_term(name: str, params: dict):
    return ENERGY.build({"name": name, **params})


def random_state(ctx: EnergyContext, rng: np.random.Generator, k: int) -> State:
    rects = rng.choice(ctx.n_rects, size=k, replace=False)
    return State(ctx, list(rects * 3 + rng.integers(0, 3, k)))


@pytest.fixture(scope="module")
def ctx() -> EnergyContext:
    # wide sides and a big tolerance so that the modularity tree has real clusters
    return EnergyContext.from_pool(random_pool(40, seed=3), max_elements=30)


@pytest.mark.parametrize("name,params", TERM_VARIANTS)
@pytest.mark.parametrize(
    "move_name,params_m",
    [
        ("birth", {}),
        ("death", {}),
        ("exchange", {"p_relabel": 0.0}),
        ("exchange", {"p_relabel": 1.0}),
    ],
)
def test_delta_matches_difference_of_totals(ctx, name, params, move_name, params_m):
    term = build_term(name, params)
    kernel = MOVES.build({"name": move_name, **params_m})
    rng = np.random.default_rng(0)
    srng = SplitMix64(1)
    checked = 0
    for trial in range(60):
        state = random_state(ctx, rng, int(rng.integers(1, 12)))
        move = kernel.propose(srng, ctx, state)
        if move is None:
            continue
        after = State(ctx, state.after(move))
        want = term.total(ctx, after) - term.total(ctx, state)
        assert term.delta(ctx, state, move) == pytest.approx(want, abs=1e-9), (trial, move)
        checked += 1
    assert checked > 30


def test_cached_state_equals_fresh_after_accepted_moves(ctx):
    terms = [build_term(n, p) for n, p in TERM_VARIANTS]
    kernels = [MOVES.build({"name": n}) for n in ("birth", "exchange", "birth", "death")]
    srng = SplitMix64(7)
    state = State(ctx, [5])
    for step in range(400):
        move = kernels[step % 4].propose(srng, ctx, state)
        if move is None:
            continue
        for t in terms:
            t.delta(ctx, state, move)  # must not touch the cache
        state.apply(move, terms, ctx)
        if step % 20 == 0:
            fresh = State(ctx, state.entries)
            for t in terms:
                cached = t.value(ctx, state.cache[t.cache_key])
                assert cached == pytest.approx(t.total(ctx, fresh), abs=1e-9)
                assert np.allclose(state.cache[t.cache_key], t.init_cache(ctx, fresh), atol=1e-9)
    assert state.k > 2
    assert sorted(np.flatnonzero(state.slot_of_rect >= 0)) == sorted(state.rects())


def test_state_rejects_two_labels_of_one_rectangle(ctx):
    with pytest.raises(ValueError):
        State(ctx, [3, 4])


def test_context_pairs_are_symmetric_and_exact():
    from furniseg.core.types import WeightedPool

    boxes = np.array([[0, 0, 10, 10], [5, 5, 25, 15], [30, 0, 40, 5]], dtype=float)
    pool = WeightedPool(boxes=boxes, probs=np.full((3, 3), 1 / 3), front_size=(20, 40))
    c = EnergyContext.from_pool(pool)
    assert c.inter[0, 1] == c.inter[1, 0] == 25.0
    assert c.ratio[0, 1] == pytest.approx(25.0 / 100.0)
    assert c.inter[0, 2] == 0 and c.inter[0, 0] == 0
    assert c.omega == 800.0
