"""Sweeps as MLflow parent/child runs on a local sqlite store, parallel jobs racing on it,
the named sweep presets, the launchers, and per-image parallelism inside one run."""

from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import signal
from pathlib import Path

import pytest

from furniseg.app.config import compose
from furniseg.app.signals import children_of, running
from furniseg.app.tracking import Run, client

PRESETS = ["cover", "overlap", "weight", "full"]
ALWAYS = (
    "structure/precision",
    "structure/recall",
    "structure/f1",
    "label/acc_mean",
    "segmentation/combined",
    "proposals/recall_initial",
    "proposals/recall",
    "proposals/pool_size",
    "time/per_image_s",
    "time/train_s",
    "time/total_s",
    "resources/peak_rss_mb",
    "time/train/objectness_s",
    "time/image/selection_s",
    "sampler/proposals_per_s",
    "sampler/acceptance",
)


def sweep_runs(uri: str, experiment: str = "furniseg"):
    """(parents, children) of every sweep in the store, read back through the client."""
    cl = client(uri)
    exp = cl.get_experiment_by_name(experiment)
    assert exp is not None, f"experiment {experiment!r} was not created"
    runs = cl.search_runs([exp.experiment_id], max_results=1000)
    parents = [r for r in runs if r.data.tags.get("furniseg.sweep") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    return cl, parents, children


def check_sweep(uri: str, n_children: int, experiment: str = "furniseg", folds: int = 2):
    """Exactly one FINISHED parent with exactly n FINISHED children, each with every metric
    and the per-fold metrics at steps 0..folds-1; no run outside the sweep."""
    cl, parents, children = sweep_runs(uri, experiment)
    assert len(parents) == 1, [p.info.run_name for p in parents]
    parent = parents[0]
    assert parent.info.status == "FINISHED"
    assert len(children) == n_children, [c.info.run_name for c in children]
    assert len({c.info.run_id for c in children}) == n_children
    assert {c.data.tags["mlflow.parentRunId"] for c in children} == {parent.info.run_id}
    for c in children:
        assert c.info.status == "FINISHED", c.info.run_name
        missing = [k for k in ALWAYS if k not in c.data.metrics]
        assert not missing, (c.info.run_name, missing)
        hist = cl.get_metric_history(c.info.run_id, "folds/structure/f1")
        assert sorted(m.step for m in hist) == list(range(folds))
    assert parent.data.tags["furniseg.children"] == str(n_children)
    return cl, parent, children


# --- the race on a fresh store, at the level of the tracking code (fast) -------------------

_barrier = None


def _init(barrier) -> None:
    global _barrier
    _barrier = barrier


def _job(args: tuple[str, str, int]) -> tuple[str, int]:
    """One sweep job as experiment.py logs it: create, params, per-fold and final metrics, end."""
    uri, parent_id, i = args
    _barrier.wait()  # all jobs hit the fresh store at the same moment
    run = Run(uri, "furniseg", name=f"job {i}", tags={"job": str(i)}, parent_id=parent_id)
    run.log_params({f"p.{k}": str(k) for k in range(150)})
    for fold in range(2):
        run.log_metrics(
            {"structure/f1": 0.1 * fold, "time/train_s": 1.0}, step=fold, prefix="folds/"
        )
    run.log_metrics({k: 0.5 for k in ALWAYS})
    run.set_tags({"done": "yes"})
    run.end("FINISHED")
    from furniseg.app import tracking

    return run.id, tracking.retries_done


@pytest.mark.parametrize("rounds", [5, pytest.param(20, marks=pytest.mark.slow)])
def test_parallel_jobs_on_fresh_sqlite_store(tmp_path: Path, rounds: int) -> None:
    """Several rounds: the launching process makes the parent (and so the experiment), then 4
    processes create, log and end their runs at once. No lost run, no duplicate, every run
    complete. Each round starts from an empty store (a copy of one freshly migrated file:
    making the schema costs seconds; the sweep test below makes it fresh every time)."""
    import shutil

    template = tmp_path / "template.db"
    client(f"sqlite:///{template}")
    ctx = mp.get_context("spawn")  # no sqlite connection inherited across fork
    barrier = ctx.Barrier(4)
    with ctx.Pool(4, initializer=_init, initargs=(barrier,)) as pool:
        for k in range(rounds):
            (tmp_path / f"round{k}").mkdir()
            shutil.copy(template, tmp_path / f"round{k}" / "mlflow.db")
            uri = f"sqlite:///{tmp_path / f'round{k}' / 'mlflow.db'}"
            parent = Run(uri, "furniseg", name="sweep", tags={"furniseg.sweep": "true"})
            got = pool.map(_job, [(uri, parent.id, i) for i in range(4)])
            ids = [g[0] for g in got]
            retries = max(g[1] for g in got)  # cumulative per worker: shows the locks were real
            parent.set_tags({"furniseg.children": "4"})
            parent.end("FINISHED")
            cl, parents, children = sweep_runs(uri)
            assert len(parents) == 1 and len(children) == 4, k
            assert sorted(c.info.run_id for c in children) == sorted(ids)
            assert sorted(c.data.tags["job"] for c in children) == ["0", "1", "2", "3"]
            for c in children:
                assert c.info.status == "FINISHED" and c.data.tags["done"] == "yes"
                assert len(c.data.params) == 150 and all(m in c.data.metrics for m in ALWAYS)
    print(f"store retries in the busiest worker over {rounds} rounds: {retries}")


# --- the named sweeps compose ---------------------------------------------------------------


def test_paper_tables_rows_zip_not_product() -> None:
    rgb = compose(["+experiment=paper_tables", "row=rgb"])
    rgbd = compose(["+experiment=paper_tables", "row=rgbd"])
    assert (rgb["optimizer"]["name"], rgb["depth"]["enabled"]) == ("rjmcmc", False)
    assert (rgbd["optimizer"]["name"], rgbd["depth"]["enabled"]) == ("rjmcmc", True)
    assert rgb["tracking"]["experiment"] == "paper_tables" and rgb["energy"] == rgbd["energy"]
    if (Path(__file__).parents[1] / "furniseg/conf/optimizer/pohlen.yaml").exists():
        base = compose(["+experiment=paper_tables", "row=baseline"])
        assert (base["optimizer"]["name"], base["depth"]["enabled"]) == ("pohlen", False)


@pytest.mark.parametrize("name", ["energy_ablation", "depth", "paper_tables"])
def test_named_sweep_presets_compose(name: str) -> None:
    cfg = compose([f"+experiment={name}"])
    assert cfg["energy"] is not None and cfg["tracking"]["experiment"] == name


def _launcher_cfg(launcher: str, *overrides: str) -> dict:
    from hydra import compose as hcompose
    from hydra import initialize_config_module
    from omegaconf import OmegaConf

    with initialize_config_module("furniseg.conf", version_base="1.3"):
        cfg = hcompose(
            "config",
            overrides=[f"hydra/launcher={launcher}", "+energy=full", *overrides],
            return_hydra_config=True,
        )
    return OmegaConf.to_container(cfg.hydra.launcher, resolve=False)


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local", "submitit_slurm", "ray"])
def test_launcher_configs_name_their_plugin(launcher: str) -> None:
    target = _launcher_cfg(launcher)["_target_"]
    module = target.rsplit(".", 1)[0]
    assert module.startswith("hydra_plugins.")
    if launcher != "ray" or importlib.util.find_spec("hydra_plugins.hydra_ray_launcher"):
        assert importlib.util.find_spec(module) is not None, target


# --- real sweeps through `python -m furniseg -m` --------------------------------------------


def sweep_args(quick: list[str], *extra: str) -> list[str]:
    return ["-m", "+energy=" + ",".join(PRESETS), *quick, *extra]


@pytest.mark.slow
def test_sweep_race_on_fresh_sqlite_20_times(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    """The real 4-job sweep with 2 joblib workers on a fresh local store, 20 times
    (FURNISEG_RACE_ROUNDS=N for another count)."""
    for k in range(int(os.environ.get("FURNISEG_RACE_ROUNDS", "20"))):
        cwd = tmp_path / f"r{k}"
        cwd.mkdir()
        proc = furniseg_cli(
            sweep_args(quick_overrides, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"), cwd
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        check_sweep(f"sqlite:///{cwd / 'runs' / 'mlflow.db'}", 4)


@pytest.mark.slow
def test_sweep_with_basic_launcher_names_children_by_preset(
    tmp_path: Path, furniseg_cli, quick_overrides
) -> None:
    proc = furniseg_cli(["-m", "+energy=cover,full", *quick_overrides], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    _, parent, children = check_sweep(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}", 2)
    assert sorted(c.data.tags["furniseg.choice.energy"] for c in children) == ["cover", "full"]
    assert "+energy=cover,full" in parent.data.tags["furniseg.overrides"]
    sweep_dir = Path(parent.data.tags["furniseg.sweep_dir"])
    assert (sweep_dir / "mlflow_parent_run_id").read_text() == parent.info.run_id


@pytest.mark.slow
def test_failed_job_ends_parent_failed(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    """A job that dies (here: a dataset folder that does not exist) must not leave the
    parent RUNNING."""
    bad = [
        o if not o.startswith("data.root=") else f"data.root={tmp_path / 'nowhere'}"
        for o in quick_overrides
    ]
    proc = furniseg_cli(["-m", "+energy=cover,full", *bad], tmp_path)
    assert proc.returncode != 0
    _, parents, children = sweep_runs(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    assert len(parents) == 1 and parents[0].info.status == "FAILED"
    assert all(c.info.status != "RUNNING" for c in children)


@pytest.mark.slow
@pytest.mark.skipif(
    importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None
    or importlib.util.find_spec("ray") is None,
    reason="the [ray] extra (hydra-ray-launcher, ray) is not installed",
)
def test_ray_launcher_two_jobs(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    """The jobs keep the default n_jobs: ray runs as many at once as it has CPUs, so each
    job's -1 is its share."""
    proc = furniseg_cli(
        [
            "-m",
            "+energy=cover,full",
            *[a for a in quick_overrides if a != "n_jobs=1"],
            "hydra/launcher=ray",
            "hydra.launcher.ray.init.num_cpus=2",
        ],
        tmp_path,
        env={"RAY_USAGE_STATS_ENABLED": "0"},
        timeout=420,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    _, _, children = check_sweep(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}", 2)
    from furniseg.app.parallel import cores_per_job, usable_cores

    share = cores_per_job(_launcher_cfg("ray"), 2, usable_cores())
    assert {c.data.tags["furniseg.n_jobs"] for c in children} == {str(share)}


@pytest.mark.slow
def test_jobs_give_the_same_result(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    """n_jobs=2 runs the two folds side by side (protocol.parallel_folds, the default) or
    one fold at a time with its images on two workers; neither changes the metrics, the
    predictions, the pictures or the traces of the serial run."""
    import json

    got, preds, files = {}, {}, {}
    runs = {
        "1": ["n_jobs=1"],
        "lanes": ["n_jobs=2"],
        "images": ["n_jobs=2", "protocol.parallel_folds=false"],
    }
    for key, extra in runs.items():
        cwd = tmp_path / key
        cwd.mkdir()
        proc = furniseg_cli(["+energy=full", *quick_overrides, *extra], cwd)
        assert proc.returncode == 0, proc.stderr[-3000:]
        (out,) = (cwd / "runs" / "outputs").iterdir()
        got[key] = json.loads((out / "metrics.json").read_text())
        lines = [json.loads(x) for x in (out / "predictions.jsonl").read_text().splitlines()]
        preds[key] = [{k: v for k, v in x.items() if k != "timings"} for x in lines]
        files[key] = sorted(str(p.relative_to(out)) for p in out.rglob("*.png"))
    assert [p["fold"] for p in preds["1"]] == [0] * 4 + [1] * 4  # eight images, in fold order
    for key in ("lanes", "images"):
        for name in ALWAYS:
            if not name.startswith(("time/", "resources/", "sampler/proposals_per_s")):
                assert got[key][name] == pytest.approx(got["1"][name]), (key, name)
        assert preds[key] == preds["1"], key
        assert files[key] == files["1"], key
    assert "energy_traces.png" in files["1"] and any(
        f.startswith("overlays/fold1_") for f in files["1"]
    )


@pytest.mark.slow
def test_store_busy_longer_than_sqlite_timeout_is_retried(tmp_path: Path) -> None:
    """Another writer holds the sqlite file for longer than the busy wait MLflow sets
    (20 s): the metrics are still logged (retried), exactly once."""
    import sqlite3
    import threading

    from furniseg.app import tracking

    db = tmp_path / "mlflow.db"
    run = Run(f"sqlite:///{db}", "furniseg", name="busy")
    locked = threading.Event()

    def hold() -> None:
        con = sqlite3.connect(db, timeout=30, isolation_level=None)
        con.execute("BEGIN EXCLUSIVE")
        locked.set()
        threading.Event().wait(23)
        con.execute("COMMIT")
        con.close()

    t = threading.Thread(target=hold)
    t.start()
    locked.wait(10)
    before = tracking.retries_done
    run.log_metrics({"structure/f1": 0.5})
    t.join()
    assert tracking.retries_done > before
    run.end()
    cl = client(f"sqlite:///{db}")
    assert [m.value for m in cl.get_metric_history(run.id, "structure/f1")] == [0.5]
    assert cl.get_run(run.id).info.status == "FINISHED"


@pytest.mark.slow
def test_energy_ablation_preset_runs_every_energy_and_prints_tables(
    tmp_path: Path, furniseg_cli, quick_overrides
) -> None:
    from furniseg.app.config import group_options

    presets = group_options("energy")
    proc = furniseg_cli(
        ["+experiment=energy_ablation", *quick_overrides, "hydra/launcher=joblib"], tmp_path
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    _, parent, children = check_sweep(
        f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}", len(presets), experiment="energy_ablation"
    )
    assert sorted(c.data.tags["furniseg.choice.energy"] for c in children) == presets
    assert parent.data.tags["furniseg.sweep_preset"] == "energy_ablation"
    assert "### Fig. 6" in proc.stdout and "| energy=full | full |" in proc.stdout


@pytest.mark.slow
def test_submitit_local_launcher_two_jobs(tmp_path: Path, furniseg_cli, quick_overrides) -> None:
    """The SLURM code path (submitit) with local processes instead of a cluster."""
    proc = furniseg_cli(
        ["-m", "+energy=cover,full", *quick_overrides, "hydra/launcher=submitit_local"], tmp_path
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    _, parent, _ = check_sweep(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}", 2)
    assert parent.data.tags["furniseg.launcher"] == "submitit_local"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("launcher", "n_jobs"),
    [("joblib", None), ("joblib", "2"), ("submitit_local", None), ("submitit_local", "2")],
    ids=["joblib-default", "joblib-2", "submitit_local-default", "submitit_local-2"],
)
def test_sweep_jobs_with_the_default_or_an_explicit_n_jobs_finish(
    tmp_path: Path, furniseg_cli, quick_overrides, launcher: str, n_jobs: str | None
) -> None:
    """Jobs side by side that keep ``n_jobs=-1`` each take their share of the cores; an
    explicit ``n_jobs=2`` starts worker pools inside the launcher's workers (the folds side by
    side). Both finish: before, a joblib job's pool died at start ("cannot find context for
    'loky'") and the job waited for ever."""
    from furniseg.app.parallel import cores_per_job, usable_cores

    args = [a for a in quick_overrides if a != "n_jobs=1"]
    args += [f"n_jobs={n_jobs}"] if n_jobs else []
    extra = ["hydra.launcher.n_jobs=2"] if launcher == "joblib" else []
    proc = furniseg_cli(
        ["-m", "+energy=cover,full", *args, f"hydra/launcher={launcher}", *extra],
        tmp_path,
        timeout=420,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "cannot find context" not in proc.stderr
    _, _, children = check_sweep(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}", 2)
    share = cores_per_job(_launcher_cfg(launcher, *extra), 2, usable_cores()) or usable_cores()
    expected = n_jobs or str(share)
    assert {c.data.tags["furniseg.n_jobs"] for c in children} == {expected}
    assert {c.data.params["n_jobs"] for c in children} == {n_jobs or "-1"}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["ctrl-c", "sigterm"]
)
def test_ctrl_c_stops_folds_side_by_side_and_keeps_their_finished_images(
    tmp_path: Path, quick_overrides, signum: int, code: int
) -> None:
    """A Ctrl-C, or a SIGTERM (``kill``, a scheduler's time limit) sent to the main process
    alone, while two folds run side by side stops both at once: their worker processes are
    terminated, not waited for and not left running; it exits 130 (143 for SIGTERM), ends
    the MLflow run as KILLED and keeps every image already segmented in predictions.jsonl
    (from the folds' part files)."""
    import json
    import subprocess
    import sys
    import time

    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env.update(MLFLOW_DISABLE_TELEMETRY="true", PYTHONWARNINGS="ignore")
    args = [*quick_overrides, "protocol.folds=4", "n_jobs=2"]
    args = [a for a in args if not a.startswith("optimizer.")]  # the default (slower) schedule
    proc = subprocess.Popen(
        [sys.executable, "-m", "furniseg", "+energy=full", *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a user's Ctrl-C: Python ignores SIGINT for good when it starts with it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    outputs = tmp_path / "runs" / "outputs"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if any(p.stat().st_size for p in outputs.glob("*/parts/fold*.jsonl")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "finished before it could be interrupted"
    workers = children_of(proc.pid)
    assert len(workers) >= 2, workers  # the two fold workers (and multiprocessing's tracker)
    t0 = time.time()
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr[-3000:]
    assert time.time() - t0 < 30, "the folds in hand were waited for"
    deadline = time.time() + 10  # the resource tracker exits once its pipe closes
    while time.time() < deadline and any(running(w) for w in workers):
        time.sleep(0.1)
    assert not [w for w in workers if running(w)], "worker processes left running"
    (out,) = outputs.iterdir()
    lines = [json.loads(x) for x in (out / "predictions.jsonl").read_text().splitlines()]
    assert 1 <= len(lines) < 8
    assert len({(x["fold"], x["image_id"]) for x in lines}) == len(lines)
    assert not (out / "parts").exists()
    coco = json.loads((out / "predictions_coco.json").read_text())
    assert {r["image_id"] for r in coco} <= {x["image_id"] for x in lines}
    cl = client(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    (run,) = cl.search_runs([cl.get_experiment_by_name("furniseg").experiment_id])
    assert run.info.status == "KILLED"


@pytest.mark.slow
@pytest.mark.parametrize(
    "how, code",
    [("kill -TERM PID", 143), ("kill -INT PID", 130), ("Ctrl-C", 130)],
    ids=["sigterm", "sigint-to-the-launcher", "ctrl-c-to-the-group"],
)
def test_a_stopped_joblib_sweep_stops_its_workers_and_ends_every_run(
    tmp_path: Path, quick_overrides, how: str, code: int
) -> None:
    """``kill PID`` (SIGTERM) and ``kill -INT PID`` reach a joblib sweep's launching process
    alone. It passes the stop on to its workers and waits for them: the jobs in hand stop as
    their own SIGTERM would (KILLED, their finished images kept), no further job starts, no
    worker is left running and the sweep exits 143 (130) with its parent run KILLED. A
    Ctrl-C reaches every process of the group: each worker stops on its own SIGINT, and the
    SIGTERM the launching process passes on after it must not cut that clean-up short.
    (Before, after a SIGTERM the launching process died at once, the parent stayed RUNNING
    and the orphaned workers ran the rest of the sweep; after ``kill -INT PID`` joblib
    killed the workers mid-job, leaving their finished images in unmerged ``parts/``.)"""
    import json
    import subprocess
    import sys
    import time

    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env.update(MLFLOW_DISABLE_TELEMETRY="true", PYTHONWARNINGS="ignore")
    args = [a for a in quick_overrides if not a.startswith("optimizer.")]  # slower jobs
    presets = "full,cover,overlap,weight,state_size,label_smoothing"
    proc = subprocess.Popen(
        [sys.executable, "-m", "furniseg", "-m", f"+energy={presets}", *args]
        + ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, for the Ctrl-C
        # a shell's background job ignores SIGINT, and the child would inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    outputs = tmp_path / "runs" / "outputs"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if any(p.stat().st_size for p in outputs.glob("*/parts/fold*.jsonl")):
            break  # a job is segmenting its test images
        time.sleep(0.05)
    assert proc.poll() is None, "finished before it could be stopped"
    workers = children_of(proc.pid)
    assert len(workers) >= 2, workers  # joblib's workers (and the resource trackers)
    t0 = time.time()
    if how == "Ctrl-C":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGTERM if how == "kill -TERM PID" else signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr[-3000:]
    assert time.time() - t0 < 30
    deadline = time.time() + 10  # the resource trackers exit once their pipes close
    while time.time() < deadline and any(running(w) for w in workers):
        time.sleep(0.1)
    assert not [w for w in workers if running(w)], "worker processes left running"
    cl, parents, children = sweep_runs(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    (parent,) = parents
    assert parent.info.status == "KILLED"
    assert 1 <= len(children) < 6, "jobs went on after the stop"
    states = [c.info.status for c in children]
    assert "KILLED" in states and set(states) <= {"KILLED", "FINISHED"}, states
    for c in children:
        out = outputs / c.info.run_id
        assert not (out / "parts").exists(), (c.info.status, stderr[-3000:])
        lines = (out / "predictions.jsonl").read_text().splitlines()
        assert all(json.loads(x)["image_id"] for x in lines)
    time.sleep(1.0)  # nothing runs on: no job writes a run after the stop
    assert len(sweep_runs(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")[2]) == len(children)
