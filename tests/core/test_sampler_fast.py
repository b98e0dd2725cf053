"""The compiled kernel runs the reference chain: same seed, same proposals, same decisions."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core import sampler
from furniseg.core.energy import EnergyContext, State, grid_pool, random_pool, total_energy
from furniseg.core.errors import ConfigError
from furniseg.core.registry import ENERGY, MOVES


def build(specs: list[tuple[str, dict, float]], registry) -> list:
    out = []
    for name, params, weight in specs:
        obj = registry.build({"name": name, **params})
        obj.weight = weight
        out.append(obj)
    return out


FULL = [("cover", {}, 1.0), ("overlap", {}, 1.0), ("weight", {}, 1.0),
        ("label_smoothing", {"tol": 30.0}, 1.0), ("layout_variance", {"tol": 30.0}, 2.0),
        ("state_size", {}, 1.0)]  # fmt: skip
VARIANT = [("cover", {"overlap_factor": 1.0}, 1.0), ("overlap", {"hard_penalty": 2.0}, 0.5),
           ("label_smoothing", {"tol": 10.0}, 1.0), ("layout_variance", {"tol": 60.0, "scale": "tol"}, 0.3),
           ("state_size", {"divisor": None}, 1.0)]  # fmt: skip
MOVES_DEFAULT = [("exchange", {"p_relabel": 0.25}, 0.78), ("birth", {}, 0.2), ("death", {}, 0.02)]
MOVES_BD = [("birth", {}, 0.5), ("death", {}, 0.5), ("exchange", {"p_relabel": 0.5}, 0.3)]


@pytest.mark.parametrize("terms,moves,n,seed", [
    (FULL, MOVES_DEFAULT, 200, 0),
    (FULL, MOVES_BD, 12, 1),   # tiny pool: births fill it, deaths hit every slot
    (VARIANT, MOVES_BD, 60, 2),
    (VARIANT, MOVES_DEFAULT, 300, 3),
])  # fmt: skip
def test_fast_path_runs_the_reference_chain(terms, moves, n, seed):
    ctx = EnergyContext.from_pool(random_pool(n, seed=seed), max_elements=20)
    t, m = build(terms, ENERGY), build(moves, MOVES)
    temps = sampler.Schedule(2.0, 0.01, 0.7, 400).temperatures()
    fast = sampler.run_fast(ctx, t, m, temps, 400, seed, [0])
    ref = sampler.run_reference(ctx, t, m, temps, 400, seed, [0])
    assert fast.proposed == ref.proposed and fast.accepted == ref.accepted
    assert np.allclose(fast.trace, ref.trace, atol=1e-9)
    assert fast.final_entries == ref.final_entries
    assert sorted(fast.best_entries) == sorted(ref.best_entries)
    best = State(ctx, fast.best_entries)
    assert fast.best_energy == pytest.approx(total_energy(ctx, best, t), abs=1e-9)
    assert fast.trace[-1] == pytest.approx(total_energy(ctx, State(ctx, fast.final_entries), t))
    assert sum(fast.accepted.values()) > 50


def test_fast_path_finds_the_grid_and_is_seeded():
    pool, truth = grid_pool(0, seed=4)
    ctx = EnergyContext.from_pool(pool)
    t, m = build(FULL, ENERGY), build(MOVES_DEFAULT, MOVES)
    temps = sampler.Schedule(1.0, 0.001, 0.9, 1000).temperatures()
    a = sampler.run_fast(ctx, t, m, temps, 1000, 11, [0])
    b = sampler.run_fast(ctx, t, m, temps, 1000, 11, [0])
    assert sorted(a.best_entries) == truth.tolist()
    assert a.best_entries == b.best_entries and np.array_equal(a.trace, b.trace)


def test_unknown_subclass_runs_on_the_reference():
    from furniseg.plugins.energy.cover import Cover

    class MyCover(Cover):
        def total(self, ctx, state):
            return 2 * super().total(ctx, state)

    assert sampler.fast_supported(build(FULL, ENERGY), build(MOVES_DEFAULT, MOVES))
    assert not sampler.fast_supported([MyCover()], build(MOVES_DEFAULT, MOVES))


def test_frozen_stop_ends_the_chain_and_is_off_when_configured_off():
    """patience > 0: the chain stops once its best energy has not fallen for that many
    temperatures; the skipped temperatures keep the frozen state. Reference = compiled."""
    pool, truth = grid_pool(0, seed=4)
    ctx = EnergyContext.from_pool(pool)
    t, m = build(FULL, ENERGY), build(MOVES_DEFAULT, MOVES)
    temps = sampler.Schedule(1.0, 0.001, 0.9, 300).temperatures()
    full = sampler.run_fast(ctx, t, m, temps, 300, 3, [0])
    off = sampler.run_fast(ctx, t, m, temps, 300, 3, [0], patience=0)
    assert full.temps_run == off.temps_run == len(temps)
    assert off.proposals == full.proposals == len(temps) * 300
    stop = sampler.run_fast(ctx, t, m, temps, 300, 3, [0], patience=10)
    ref = sampler.run_reference(ctx, t, m, temps, 300, 3, [0], patience=10)
    assert 10 <= stop.temps_run < len(temps)
    assert stop.proposals == stop.temps_run * 300 < full.proposals
    assert ref.temps_run == stop.temps_run and ref.proposed == stop.proposed
    assert ref.final_entries == stop.final_entries and np.allclose(ref.trace, stop.trace)
    assert ref.late_counts == stop.late_counts and stop.n_late == full.n_late
    assert np.all(stop.trace[stop.temps_run - 1 :] == stop.trace[-1])  # frozen state kept
    assert sorted(stop.best_entries) == sorted(full.best_entries) == truth.tolist()
    # the same prefix: the stopped chain is the full chain cut short
    assert np.array_equal(stop.trace[: stop.temps_run], full.trace[: stop.temps_run])
    assert stop.info()["temperatures_run"] == stop.temps_run


def test_a_compiled_piece_must_be_a_top_level_njit_function():
    from numba import njit

    from furniseg.core import kernel
    from furniseg.plugins.moves.birth import COMPILED as BIRTH

    def plain(par, a0, a1, a2, k, omega):
        return 0.0

    @njit
    def nested(par, a0, a1, a2, k, omega):
        return 0.0

    for fn, why in [(plain, "numba @njit"), (nested, "top of an importable module")]:
        with pytest.raises(ConfigError, match=why):
            kernel.source([kernel.CompiledTerm(value=fn)], [BIRTH])


def test_the_chain_is_composed_of_the_configured_pieces_only(tmp_path, monkeypatch):
    from furniseg.core import kernel

    monkeypatch.setenv("FURNISEG_KERNEL_DIR", str(tmp_path))
    t = build([("cover", {}, 1.0), ("weight", {}, 1.0)], ENERGY)
    m = build([("birth", {}, 0.5), ("death", {}, 0.5)], MOVES)
    ctx = EnergyContext.from_pool(random_pool(30, seed=1))
    pieces, *_ = sampler.pack_terms(ctx, t)
    text = kernel.source(pieces, [x.fast_spec()[0] for x in m])
    assert "cover_change" in text and "weight_change" in text
    assert "overlap" not in text and "exchange" not in text and "clusters(adj" not in text
    a = kernel.compose(pieces, [x.fast_spec()[0] for x in m])
    assert kernel.compose(pieces, [x.fast_spec()[0] for x in m]) is a
    assert [p.name for p in tmp_path.glob("*.py")] == [f"{a.__name__}.py"]
