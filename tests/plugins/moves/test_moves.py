"""Moves propose valid states, uniformly, with proposal ratios that invert each other."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.stats import chisquare

from furniseg.core.energy import EnergyContext, SplitMix64, State, random_pool
from furniseg.core.registry import MOVES, init_parameters

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf" / "moves"


@pytest.fixture(scope="module")
def ctx() -> EnergyContext:
    return EnergyContext.from_pool(random_pool(8, seed=0), max_elements=5)


def test_birth_is_uniform_over_free_entries_and_respects_the_caps(ctx):
    birth = MOVES.build({"name": "birth"})
    rng = SplitMix64(0)
    state = State(ctx, [0, 7])  # rectangles 0 and 2
    counts = np.zeros(ctx.n_entries)
    for _ in range(12000):
        counts[birth.propose(rng, ctx, state).add] += 1
    assert counts[:3].sum() == 0 and counts[6:9].sum() == 0  # never a held rectangle
    free = np.r_[counts[3:6], counts[9:]]
    assert chisquare(free).pvalue > 1e-3
    full = State(ctx, [0, 3, 6, 9, 12])  # max_elements reached
    assert birth.propose(rng, ctx, full) is None


def test_death_and_birth_ratios_invert(ctx):
    birth, death = MOVES.build({"name": "birth"}), MOVES.build({"name": "death"})
    rng = SplitMix64(1)
    state = State(ctx, [0, 7, 11])
    move = birth.propose(rng, ctx, state)
    after = State(ctx, state.after(move))
    back = death.propose(rng, ctx, after)
    # log q ratios of a move and its reverse cancel (k=3 -> 4 -> 3)
    assert move.log_q + back.log_q == pytest.approx(0.0)
    assert move.log_q == pytest.approx(np.log(3 * (8 - 3) / 4))
    assert death.propose(rng, ctx, State(ctx, [5])) is None  # never the empty state


def test_exchange_relabels_or_swaps_to_a_free_rectangle(ctx):
    relabel = MOVES.build({"name": "exchange", "p_relabel": 1.0})
    swap = MOVES.build({"name": "exchange", "p_relabel": 0.0, "p_local": 0.0})
    rng = SplitMix64(2)
    state = State(ctx, [0, 7, 11])
    for _ in range(200):
        m = relabel.propose(rng, ctx, state)
        old = state.entries[m.slot]
        assert m.add // 3 == old // 3 and m.add != old and m.log_q == 0.0
        m = swap.propose(rng, ctx, state)
        assert state.slot_of_rect[m.add // 3] < 0
        State(ctx, state.after(m))  # valid: no rectangle twice


def test_default_mixture_is_the_release_one():
    cfg = yaml.safe_load((CONF / "default.yaml").read_text())
    w = {k: v["weight"] for k, v in cfg["kernels"].items()}
    assert w == {"exchange": 0.78, "birth": 0.20, "death": 0.02}
    for key, params in cfg["kernels"].items():
        params = {k: v for k, v in params.items() if k != "weight"}
        assert set(params) <= set(init_parameters(MOVES.get(key)))


def test_local_exchange_draws_overlapping_neighbours_with_the_right_ratio():
    ctx = EnergyContext.from_pool(random_pool(60, seed=1))
    local = MOVES.build({"name": "exchange", "p_relabel": 0.0, "p_local": 1.0, "local_iou": 0.2})
    ptr, idx = ctx.neighbours(0.2)
    iou = ctx.inter / (ctx.areas[:, None] + ctx.areas[None, :] - ctx.inter)
    assert all(set(idx[ptr[r] : ptr[r + 1]]) == set(np.flatnonzero(iou[r] >= 0.2)) - {r}
               for r in range(60))  # fmt: skip
    rng = SplitMix64(3)
    state = State(ctx, [0, 30, 61])
    seen = 0
    for _ in range(300):
        m = local.propose(rng, ctx, state)
        if m is None:
            continue
        seen += 1
        q, r = state.entries[m.slot] // 3, m.add // 3
        assert iou[q, r] >= 0.2 and state.slot_of_rect[r] < 0
        n_q, n_r = ptr[q + 1] - ptr[q], ptr[r + 1] - ptr[r]
        assert m.log_q == pytest.approx(np.log(n_q / n_r))
    assert seen > 50
