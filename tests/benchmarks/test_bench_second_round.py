"""bench_second_round: the halves a second proposal round adds, and the benchmark end to end."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_second_round import main, trusted_halves  # noqa: E402


def test_only_trusted_boxes_are_halved_both_ways():
    boxes = np.array([[0.0, 0.0, 100.0, 60.0], [200.0, 0.0, 300.0, 60.0]])
    out = trusted_halves(boxes, np.array([0.9, 0.2]), 0.5, min_side=10, max_iou=0.85)
    expected = [[0, 0, 50, 60], [50, 0, 100, 60], [0, 0, 100, 30], [0, 30, 100, 60]]
    assert sorted(out.tolist()) == sorted(np.array(expected, float).tolist())
    assert len(trusted_halves(boxes, np.array([0.5, 0.5]), 0.5, 10, 0.85)) == 0  # strictly above


def test_halves_below_the_size_floor_or_already_in_the_pool_are_left_out():
    boxes = np.array([[0.0, 0.0, 100.0, 40.0], [0.0, 0.0, 50.0, 40.0]])
    # the left half is the second box; top/bottom halves are 20 px high, under the floor
    out = trusted_halves(boxes, np.array([1.0, 0.0]), 0.5, min_side=25, max_iou=0.85)
    assert out.tolist() == [[50.0, 0.0, 100.0, 40.0]]
    # halves that repeat each other are kept once
    twin = np.array([[0.0, 0.0, 100.0, 40.0], [0.0, 0.0, 100.0, 41.0]])
    out = trusted_halves(twin, np.ones(2), 0.5, min_side=10, max_iou=0.85)
    assert len(out) == 4


@pytest.mark.slow
def test_the_benchmark_runs_a_fold_and_its_unchanged_pool_row_is_the_pipelines(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    args = ["--n", "6", "--folds", "2", "--only", "0", "--above", "0.5"]
    args += ["--models", str(tmp_path / "models"), "--set", "objectness.fit_images=3"]
    assert main(args) == 0
    first = capsys.readouterr().out
    rows = [ln.split() for ln in first.splitlines() if ln.strip().startswith(("pool", ">"))]
    assert [r[0] for r in rows] == ["pool", ">"]
    assert int(rows[0][1]) == 0  # nothing added to the pipeline's own pool
    assert (tmp_path / "models" / "fold0").is_dir()
    assert main(args) == 0  # the saved fold pipeline is loaded: the same figures
    again = capsys.readouterr().out
    assert [ln for ln in again.splitlines() if "ready" not in ln] == [
        ln for ln in first.splitlines() if "ready" not in ln
    ]
