"""The chain samples the right posterior (T = 1), is seeded, and the moves' MHG ratios hold."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.stats import chisquare

from furniseg.core import sampler
from furniseg.core.energy import EnergyContext, SplitMix64, State, total_energy
from furniseg.core.registry import ENERGY, MOVES
from furniseg.core.types import WeightedPool
from furniseg.plugins.moves.birth import Birth


def tiny_ctx(n_rects: int = 2) -> EnergyContext:
    boxes = np.array([[0, 0, 60, 40], [40, 10, 100, 50], [0, 40, 100, 80]], dtype=float)[:n_rects]
    probs = np.array([[0.6, 0.3, 0.1], [0.2, 0.5, 0.3], [0.1, 0.1, 0.8]])[:n_rects]
    return EnergyContext.from_pool(WeightedPool(boxes=boxes, probs=probs, front_size=(80, 100)))


def full_terms() -> list:
    # O(1) energies everywhere (hard penalty small) so every state has real mass
    specs = [
        ("cover", {}),
        ("overlap", {"hard_penalty": 0.5}),
        ("weight", {}),
        ("label_smoothing", {"tol": 50.0}),
        ("layout_variance", {"tol": 50.0, "scale": "tol"}),
        ("state_size", {}),
    ]
    return [ENERGY.build({"name": n, **p}) for n, p in specs]


def all_states(ctx: EnergyContext) -> list[tuple[int, ...]]:
    """Non-empty states with at most one entry per rectangle."""
    out = []
    for choice in itertools.product(range(4), repeat=ctx.n_rects):  # 3 = absent
        entries = tuple(sorted(r * 3 + c for r, c in enumerate(choice) if c < 3))
        if entries:
            out.append(entries)
    return out


def visit_frequencies(ctx, terms, moves, n_samples: int, thin: int, seed: int):
    cum, log_mix, _ = sampler.mixture(moves)
    rng = SplitMix64(seed)
    state = State(ctx, [0])
    counts: dict[tuple[int, ...], int] = {}
    for _ in range(200):
        sampler.step(rng, ctx, state, terms, moves, cum, log_mix, 1.0)
    for _ in range(n_samples):
        for _ in range(thin):
            sampler.step(rng, ctx, state, terms, moves, cum, log_mix, 1.0)
        key = tuple(sorted(state.entries))
        counts[key] = counts.get(key, 0) + 1
    return counts


def posterior_check(ctx, terms, moves, n_samples=6000, thin=12, seed=0) -> float:
    states = all_states(ctx)
    energies = np.array([total_energy(ctx, State(ctx, list(s)), terms) for s in states])
    p = np.exp(-(energies - energies.min()))
    p /= p.sum()
    counts = visit_frequencies(ctx, terms, moves, n_samples, thin, seed)
    assert set(counts) <= set(states), "the chain left the state space"
    observed = np.array([counts.get(s, 0) for s in states])
    return float(chisquare(observed, p * observed.sum()).pvalue)


def kernels(**weights: float) -> list:
    out = []
    for name, w in weights.items():
        # a low IoU threshold so that the tiny pool has neighbours for the local exchange
        params = {"local_iou": 0.1} if name == "exchange" else {}
        k = MOVES.build({"name": name, **params})
        k.weight = w
        out.append(k)
    return out


def test_birth_death_alone_samples_exact_posterior():
    ctx = tiny_ctx(2)
    # birth/death alone mixes slowly (no death from one element): thin more
    moves = kernels(birth=0.6, death=0.4)
    assert posterior_check(ctx, full_terms(), moves, n_samples=3000, thin=40) > 1e-3


def test_full_mixture_samples_exact_posterior():
    ctx = tiny_ctx(3)
    moves = kernels(exchange=0.5, birth=0.3, death=0.2)
    assert posterior_check(ctx, full_terms(), moves, n_samples=5000, thin=12) > 1e-3


class PaperBirth(Birth):
    """Eq. 15 as printed: (N - k) / k with N counted in entries -- not reversible."""

    def propose(self, rng, ctx, state):
        move = super().propose(rng, ctx, state)
        if move is not None:
            k = state.k
            move.log_q = math.log(3 * ctx.n_rects - k) - math.log(k)
        return move


def test_the_printed_ratio_fails_the_same_check():
    ctx = tiny_ctx(2)
    bad = PaperBirth()
    bad.weight = 0.6
    bad.plugin_name = "birth"
    moves = [bad, *kernels(death=0.4)]
    assert posterior_check(ctx, full_terms(), moves, n_samples=2000, thin=20) < 1e-6


def test_same_seed_same_chain_and_seeds_differ():
    ctx = tiny_ctx(3)
    moves = kernels(exchange=0.78, birth=0.2, death=0.02)
    temps = np.array([1.0, 0.5, 0.1])
    a = sampler.run_reference(ctx, full_terms(), moves, temps, 300, 5, [0])
    b = sampler.run_reference(ctx, full_terms(), moves, temps, 300, 5, [0])
    c = sampler.run_reference(ctx, full_terms(), moves, temps, 300, 6, [0])
    assert a.best_entries == b.best_entries and np.array_equal(a.trace, b.trace)
    assert a.accepted == b.accepted
    assert a.accepted != c.accepted or not np.array_equal(a.trace, c.trace)


def test_best_energy_is_the_energy_of_the_best_state():
    ctx = tiny_ctx(3)
    terms = full_terms()
    res = sampler.run_reference(
        ctx, terms, kernels(exchange=0.5, birth=0.3, death=0.2), np.array([1.0, 0.1]), 500, 1, [0]
    )
    assert res.best_energy == pytest.approx(total_energy(ctx, State(ctx, res.best_entries), terms))
    best_possible = min(total_energy(ctx, State(ctx, list(s)), terms) for s in all_states(ctx))
    assert res.best_energy == pytest.approx(best_possible)


def test_mixture_without_reverse_is_a_config_error():
    from furniseg.core.errors import ConfigError

    with pytest.raises(ConfigError, match="reverse"):
        sampler.mixture(kernels(birth=1.0, exchange=1.0))


def test_splitmix_is_uniform_and_seeded():
    a, b = SplitMix64(3), SplitMix64(3)
    xs = np.array([a.random() for _ in range(20000)])
    assert [b.random() for _ in range(5)] == list(xs[:5])
    assert 0 <= xs.min() and xs.max() < 1 and abs(xs.mean() - 0.5) < 0.01
    ints = np.bincount([a.integers(3) for _ in range(30000)], minlength=3)
    assert ints.min() > 9500
