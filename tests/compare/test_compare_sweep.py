"""``python -m furniseg.compare`` on the result of a real 4-job sweep: what it writes is what
the runs logged."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1]))  # the sweep checks live in tests/test_sweeps.py
from test_sweeps import PRESETS, check_sweep  # noqa: E402


@pytest.mark.slow
def test_compare_on_a_sweep(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    args = [
        "-m",
        "+energy=" + ",".join(PRESETS),
        *quick_overrides,
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
    ]
    proc = furniseg_cli(args, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    uri = f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}"
    cl, parent, children = check_sweep(uri, 4)

    proc = furniseg_cli([], tmp_path, module="furniseg.compare")  # the default store, latest sweep
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "runs" / "compare" / parent.info.run_id
    assert f"wrote {out}" in proc.stdout
    md = (out / "tables.md").read_text()
    assert md.strip() in proc.stdout

    summary = json.loads((out / "compare.json").read_text())
    by_id = {c.info.run_id: c for c in children}
    assert sorted(r["run_id"] for r in summary["runs"]) == sorted(by_id)
    for r, f1, acc in zip(
        summary["runs"],
        summary["fig6"]["structure_f1"],
        summary["fig6"]["mean_label_accuracy"],
        strict=True,
    ):
        m = by_id[r["run_id"]].data.metrics
        assert r["metrics"] == pytest.approx(m)
        assert f1 == pytest.approx(m["structure/f1"]) and acc == pytest.approx(m["label/acc_mean"])
        assert r["label"] == f"energy={r['energy']}"  # named by what differs between the runs
        row = f"| energy={r['energy']} | rjmcmc | RGB | {r['energy']} | " + " | ".join(
            f"{100 * m[k]:.1f}" for k in ("structure/precision", "structure/recall", "structure/f1")
        )
        assert row in md
        conf_path = cl.download_artifacts(r["run_id"], "confusion.npy", str(tmp_path / r["run_id"]))
        assert summary["confusion"][r["run_id"]] == np.load(conf_path).tolist()
    assert len(summary["overlays"]) >= 1
    for name in summary["overlays"]:
        assert (out / "overlays" / name).stat().st_size > 1000
    logged = {a.path for a in cl.list_artifacts(parent.info.run_id, "compare")}
    assert "compare/tables.md" in logged and "compare/fig6_energy.png" in logged
