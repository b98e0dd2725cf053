"""optimizer=rjmcmc: finds a hidden grid, reports what the pipeline logs, is reproducible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from furniseg.core.energy import grid_pool
from furniseg.core.pipeline import build_components
from furniseg.core.registry import ENERGY, MOVES, OPTIMIZER, init_parameters

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf"


def load(group: str, option: str) -> dict:
    return yaml.safe_load((CONF / group / f"{option}.yaml").read_text())


def terms_of(preset: str) -> list:
    return build_components(load("energy", preset)["terms"], ENERGY, "energy.terms")


def default_moves() -> list:
    return build_components(load("moves", "default")["kernels"], MOVES, "moves.kernels")


def test_finds_the_hidden_grid_with_the_full_energy():
    pool, truth = grid_pool(0, seed=2)
    opt = OPTIMIZER.build(load("optimizer", "rjmcmc"))  # the default schedule
    sel = opt.select(pool, terms_of("full"), default_moves(), seed=0)
    assert sorted(sel.entries.tolist()) == truth.tolist()
    assert sel.info["backend"] == "fast"
    info = sel.info
    for key in ("trace", "acceptance", "acceptance_by_move", "proposals", "proposals_per_s",
                "seconds"):  # fmt: skip
        assert key in info
    assert set(info["acceptance_by_move"]) == {"birth", "death", "exchange"}
    assert info["proposals"] == len(info["trace"]) * opt.steps_per_temp
    assert 0 < info["acceptance"] < 1
    assert sel.confidence is not None and sel.confidence.shape == sel.entries.shape
    assert ((0 <= sel.confidence) & (sel.confidence <= 1)).all()
    assert (
        sel.energy == pytest.approx(info["trace"].min(), abs=0.5)
        or sel.energy <= info["trace"].min()
    )


def test_reference_and_fast_backends_select_the_same():
    pool, _ = grid_pool(2, seed=5)
    cfg = {**load("optimizer", "rjmcmc"), "alpha": 0.7, "steps_per_temp": 300}
    fast = OPTIMIZER.build({**cfg, "backend": "fast"})
    ref = OPTIMIZER.build({**cfg, "backend": "reference"})
    a = fast.select(pool, terms_of("full"), default_moves(), seed=1)
    b = ref.select(pool, terms_of("full"), default_moves(), seed=1)
    assert sorted(a.entries.tolist()) == sorted(b.entries.tolist())
    assert a.energy == pytest.approx(b.energy, abs=1e-9)
    assert np.allclose(a.info["trace"], b.info["trace"], atol=1e-9)


def test_seeded_and_reproducible():
    pool, _ = grid_pool(3, seed=1)
    opt = OPTIMIZER.build(
        {"name": "rjmcmc", "alpha": 0.7, "steps_per_temp": 200, "backend": "reference"}
    )
    a = opt.select(pool, terms_of("cover_overlap"), default_moves(), seed=3)
    b = opt.select(pool, terms_of("cover_overlap"), default_moves(), seed=3)
    assert np.array_equal(a.entries, b.entries) and np.array_equal(a.info["trace"], b.info["trace"])


@pytest.mark.parametrize("option", ["rjmcmc", "rjmcmc_release"])
def test_yaml_keys_are_parameters(option):
    cfg = load("optimizer", option)
    cls = OPTIMIZER.get(cfg.pop("name"))
    assert set(cfg) <= set(init_parameters(cls))


def test_release_schedule_is_the_release_one():
    opt = OPTIMIZER.build(load("optimizer", "rjmcmc_release"))
    assert opt.schedule().n_proposals == pytest.approx(1.84e6, rel=0.01)


def test_every_energy_preset_builds_and_says_what_it_is():
    presets = sorted(p.stem for p in (CONF / "energy").glob("*.yaml"))
    assert {
        "full",
        "cover",
        "overlap",
        "weight",
        "cover_overlap",
        "cover_overlap_weight",
        "label_smoothing",
        "layout_variance",
        "state_size",
    } <= set(presets)
    for p in presets:
        assert (CONF / "energy" / f"{p}.yaml").read_text().startswith("#")
        assert terms_of(p)


@pytest.mark.parametrize("n", [0, 1])
def test_empty_and_single_rectangle_pools(n):
    from furniseg.core.types import WeightedPool

    pool = WeightedPool(
        boxes=np.array([[0.0, 0.0, 50.0, 40.0]])[:n], probs=np.array([[0.2, 0.7, 0.1]])[:n],
        front_size=(40, 50),
    )  # fmt: skip
    opt = OPTIMIZER.build({"name": "rjmcmc", "alpha": 0.5, "steps_per_temp": 50})
    sel = opt.select(pool, terms_of("full"), default_moves(), seed=0)
    assert sel.entries.tolist() == ([] if n == 0 else [1])  # the one rectangle, best label
    assert "proposals_per_s" in sel.info and "acceptance_by_move" in sel.info
