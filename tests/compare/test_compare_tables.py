"""``furniseg.compare`` on a real MLflow store filled with known runs: the tables, the
Fig. 6 values, the confusion matrices and the overlays must be exactly those runs'."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from furniseg.app.tracking import Run, client
from furniseg.compare import compare

KNOWN = {  # label -> (optimizer, depth, energy, metrics)
    "cover": (
        "rjmcmc",
        False,
        "cover",
        {
            "structure/precision": 0.5,
            "structure/recall": 0.25,
            "structure/f1": 1 / 3,
            "label/acc_door": 0.8,
            "label/acc_drawer": 0.6,
            "label/acc_shelf": 0.4,
            "label/acc_mean": 0.6,
            "segmentation/combined": 0.15,
        },
    ),
    "full": (
        "rjmcmc",
        True,
        "full",
        {
            "structure/precision": 0.9,
            "structure/recall": 0.8,
            "structure/f1": 0.847,
            "label/acc_door": 1.0,
            "label/acc_drawer": 0.75,
            "label/acc_mean": 0.875,
            "segmentation/combined": 0.7,
        },
    ),
}
CONF = {
    "cover": np.array([[4, 1, 0], [0, 3, 2], [1, 1, 2]]),
    "full": np.array([[5, 0, 0], [1, 3, 0], [0, 0, 0]]),
}


def make_sweep(root: Path, with_overlays: bool = True) -> tuple[str, str, dict[str, str]]:
    """A parent and two children as a real sweep logs them; returns (uri, parent id, ids)."""
    import cv2

    uri = f"sqlite:///{root / 'mlflow.db'}"
    parent = Run(
        uri,
        "furniseg",
        name="sweep",
        tags={"furniseg.sweep": "true", "furniseg.overrides": "+energy=cover,full"},
    )
    ids = {}
    for i, (label, (opt, depth, energy, metrics)) in enumerate(KNOWN.items()):
        run = Run(
            uri,
            "furniseg",
            name=f"+energy={label}",
            parent_id=parent.id,
            tags={
                "furniseg.overrides": f"+energy={energy} data.n=8",
                "furniseg.choice.energy": energy,
            },
        )
        run.log_params({"optimizer.name": opt, "depth.enabled": str(depth)})
        run.log_metrics(metrics)
        art = root / f"art{i}"
        (art / "overlays").mkdir(parents=True)
        np.save(art / "confusion.npy", CONF[label])
        if with_overlays:
            for stem in ("fold0_a", "fold1_b"):
                img = np.full((30 + 10 * i, 40, 3), 60 * i, np.uint8)  # tells the runs apart
                cv2.imwrite(str(art / "overlays" / f"{stem}.png"), img)
            cv2.imwrite(str(art / "overlays" / f"only{i}.png"), np.zeros((5, 5, 3), np.uint8))
        run.log_artifacts(art)
        run.end("FINISHED")
        ids[label] = run.id
    failed = Run(uri, "furniseg", name="+energy=weight", parent_id=parent.id)
    failed.end("FAILED")
    parent.end("FINISHED")
    return uri, parent.id, ids


def cells(md: str, first: str) -> list[str]:
    """The cells of the Markdown table row whose first cell is ``first``, per table."""
    rows = [ln for ln in md.splitlines() if ln.startswith(f"| {first} |")]
    return [[c.strip() for c in r.strip("|").split("|")] for r in rows]


@pytest.fixture(scope="module")
def sweep_store(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, str, dict[str, str]]:
    root = tmp_path_factory.mktemp("store")
    return (root, *make_sweep(root))


def test_tables_charts_and_overlays_match_the_runs(sweep_store, tmp_path: Path) -> None:
    _, uri, parent_id, ids = sweep_store
    rep = compare(out=tmp_path / "out", tracking_uri=uri)
    assert rep.selection.parent_id == parent_id  # the latest sweep, found by itself
    assert len(rep.selection.skipped) == 1  # the FAILED child is left out, and said so
    md = (tmp_path / "out" / "tables.md").read_text()
    assert md == rep.markdown
    for label, (opt, depth, energy, m) in KNOWN.items():
        t1, t2, t3, f6, _ = cells(md, f"energy={label}")
        assert t1 == [
            f"energy={label}",
            opt,
            "RGB-D" if depth else "RGB",
            energy,
            *(
                f"{100 * m[k]:.1f}"
                for k in ("structure/precision", "structure/recall", "structure/f1")
            ),
        ]
        want = [
            f"{100 * m[k]:.1f}" if k in m else "–"
            for k in (
                "label/acc_door",
                "label/acc_drawer",
                "label/acc_shelf",
                "label/acc_mean",
                "segmentation/combined",
            )
        ]
        assert t2[4:] == want
        norm = CONF[label] / np.maximum(CONF[label].sum(axis=1, keepdims=True), 1)
        want_door_row = [f"{100 * v:.1f}" for v in norm[0]]
        assert t3[1:] == ["door", *want_door_row]
        assert f6 == [
            f"energy={label}",
            energy,
            f"{100 * m['structure/f1']:.1f}",
            f"{100 * m['label/acc_mean']:.1f}",
        ]
    # the paper's rows stand beside ours
    assert cells(md, "paper 2017, RGB-D")[0][4:] == ["73.5", "79.9", "76.6"]
    assert cells(md, "[26] (Pohlen 2016)")[1][4:] == ["91.9", "71.7", "15.5", "59.7", "33.8"]
    # a class never detected shows as "–", not as 0
    shelf_full = [r for r in md.splitlines() if re.match(r"\|\s+\|\s+shelf \|", r)][-1]
    assert shelf_full.count("–") == 3

    summary = json.loads((tmp_path / "out" / "compare.json").read_text())
    assert summary["fig6"]["labels"] == ["energy=cover", "energy=full"]
    assert summary["fig6"]["structure_f1"] == pytest.approx(
        [KNOWN[k][3]["structure/f1"] for k in KNOWN]
    )
    assert summary["fig6"]["mean_label_accuracy"] == pytest.approx([0.6, 0.875])
    assert {summary["confusion"][ids[k]] == CONF[k].tolist() for k in KNOWN} == {True}
    for png in ("fig6_energy.png", "confusion.png"):
        assert (tmp_path / "out" / png).stat().st_size > 5000

    # overlays: only the images every run has, each run's picture stacked under a title
    import cv2

    assert sorted(summary["overlays"]) == ["fold0_a.png", "fold1_b.png"]
    stacked = cv2.imread(str(tmp_path / "out" / "overlays" / "fold0_a.png"))
    assert stacked.shape[0] == (30 + 22) + (40 + 22)
    assert (stacked[22:52] == 0).all() and (stacked[52 + 22 :] == 60).all()

    # and everything was logged to the parent run
    cl = client(uri)
    logged = {a.path for a in cl.list_artifacts(parent_id, "compare")}
    assert {
        "compare/tables.md",
        "compare/fig6_energy.png",
        "compare/confusion.png",
        "compare/compare.json",
    } <= logged


def test_cli_prints_tables_and_selects_by_parent(sweep_store, tmp_path: Path, furniseg_cli) -> None:
    _, uri, parent_id, _ = sweep_store
    proc = furniseg_cli(
        [f"tracking_uri={uri}", f"parent={parent_id}", f"out={tmp_path / 'o'}"],
        tmp_path,
        module="furniseg.compare",
    )
    assert proc.returncode == 0, proc.stderr
    assert "### Table 1" in proc.stdout and "| energy=full | rjmcmc | RGB-D | full |" in proc.stdout
    assert (tmp_path / "o" / "tables.md").exists()


def test_no_runs_is_one_line_and_exit_2(tmp_path: Path, furniseg_cli) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = furniseg_cli([], empty, module="furniseg.compare")
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "no runs" in proc.stderr
    assert not (empty / "runs").exists()  # reading made no store


@pytest.mark.parametrize(
    "args",
    [["experiment=nope"], ["parent=0123456789abcdef"], ["experiment=other"], ["overlays=many"]],
)
def test_nothing_to_compare_is_one_line_and_exit_2(sweep_store, args, capsys) -> None:
    from furniseg.compare.__main__ import main

    _, uri, _, _ = sweep_store
    Run(uri, "other").end()  # an experiment with a run but no metrics
    with pytest.raises(SystemExit) as exc:
        main([f"tracking_uri={uri}", *args])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.strip().splitlines()) == 1, err


def test_runs_from_different_installs_are_flagged(tmp_path: Path) -> None:
    from furniseg.app.versions import library_versions

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    here = library_versions()
    ids = []
    for i, tags in enumerate([{}, {"furniseg.lib.opencv": "0.0.1"}]):
        run = Run(uri, "furniseg", name=f"run{i}", tags={"furniseg.overrides": f"seed={i}", **tags})
        run.log_params({"optimizer.name": "rjmcmc", "depth.enabled": "True"})
        run.log_metrics(KNOWN["full"][3])
        run.end("FINISHED")
        ids.append(run.id)
    rep = compare(experiment="furniseg", out=tmp_path / "out", tracking_uri=uri, overlays=0)
    assert "### Library versions differ" in rep.markdown
    by_label = {r.run_id: r.label for r in rep.selection.rows}
    (row,) = cells(rep.markdown, "opencv")
    want = {ids[0]: here["opencv"], ids[1]: "0.0.1"}
    assert row[1:] == [want[r.run_id] for r in rep.selection.rows] and len(by_label) == 2
    assert not cells(rep.markdown, "numpy")  # only what differs is listed
    assert not cells(rep.markdown, "machine cpu")  # both runs were made here
    summary = json.loads((tmp_path / "out" / "compare.json").read_text())
    got = {r["run_id"]: r["versions"]["opencv"] for r in summary["runs"]}
    assert got == want


def test_runs_from_one_install_have_no_versions_section(sweep_store, tmp_path: Path) -> None:
    _, uri, parent_id, _ = sweep_store
    rep = compare(parent=parent_id, out=tmp_path / "o", tracking_uri=uri, overlays=0)
    assert "Library versions" not in rep.markdown


def test_runs_from_different_machines_are_flagged(tmp_path: Path) -> None:
    """One pinned install gives figures a point or two apart on two machines, so a
    comparison across machines says which facts differ (``furniseg.machine.*`` tags)."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    for i, cpu in enumerate(["AMD EPYC", "Intel(R) Xeon(R) Platinum 8375C"]):
        run = Run(uri, "furniseg", name=f"run{i}", tags={"furniseg.overrides": f"seed={i}"})
        run.set_tags({"furniseg.machine.cpu": cpu})  # as if made on that machine
        run.log_params({"optimizer.name": "rjmcmc", "depth.enabled": "True"})
        run.log_metrics(KNOWN["full"][3])
        run.end("FINISHED")
    rep = compare(experiment="furniseg", out=tmp_path / "out", tracking_uri=uri, overlays=0)
    assert "### Library versions differ" in rep.markdown
    (row,) = cells(rep.markdown, "machine cpu")
    assert sorted(row[1:]) == ["AMD EPYC", "Intel(R) Xeon(R) Platinum 8375C"]
    assert not cells(rep.markdown, "opencv")


def test_without_a_sweep_the_latest_runs_are_compared(tmp_path: Path) -> None:
    """No sweep and no experiment named: the latest top-level runs of the experiment used
    last, and a run left out says why (a protocol=full run has no held-out score)."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    old = Run(uri, "older", name="old", tags={"furniseg.overrides": "seed=9"})
    old.log_metrics(KNOWN["full"][3])
    old.end("FINISHED")
    ids = []
    for i in range(2):
        run = Run(uri, "furniseg", name=f"run{i}", tags={"furniseg.overrides": f"seed={i}"})
        run.log_params({"optimizer.name": "rjmcmc", "depth.enabled": "True"})
        run.log_metrics(KNOWN["full"][3])
        run.end("FINISHED")
        ids.append(run.id)
    full = Run(uri, "furniseg", name="full", tags={"furniseg.protocol": "full"})
    full.end("FINISHED")
    rep = compare(out=tmp_path / "out", tracking_uri=uri, overlays=0)
    assert rep.selection.parent_id is None and rep.selection.experiment == "furniseg"
    assert [r.run_id for r in rep.selection.rows] == ids  # oldest first
    assert [r.label for r in rep.selection.rows] == ["seed=0", "seed=1"]
    assert "its latest 2 run(s) (no sweep)" in rep.markdown.splitlines()[0]
    assert f"1 run(s) left out: {full.id} (protocol=full: no held-out score)" in rep.markdown
