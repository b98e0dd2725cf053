"""``python -m furniseg.predict`` as a user runs it: real subprocesses, real signals, and the
round trip train (protocol=full) -> predict on a separately generated set."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest
from furniseg_toy import tiny as T


def env() -> dict[str, str]:
    e = {
        k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "HYDRA_FULL_ERROR")
    }
    e.update(MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", PYTHONUNBUFFERED="1")
    return e


def cli(*args: str, cwd: Path, module: str = "furniseg.predict", timeout: float = 600):
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        env=env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def picture_folder(d: Path, n: int, first: int = 0) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for i in range(first, first + n):
        cv2.imwrite(str(d / f"img{i:02d}.png"), T.furniture(i + 80, 240, 320).rgb[..., ::-1])
    return d


def test_exit_codes_and_one_line_per_bad_file(tmp_path, real_model):
    d = picture_folder(tmp_path / "imgs", 1)
    (d / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0 definitely not a jpeg")
    r = cli(f"model={real_model}", f"input={d}", f"out={tmp_path / 'out'}", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [
        f"error: {d / 'broken.jpg'}: the image file is truncated (incomplete download or copy?)",
        "1 of 2 images failed",
    ]
    assert (tmp_path / "out" / "elements" / "img00.json").is_file()
    r = cli(f"model={tmp_path}", f"input={d}", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a furniseg model" in r.stderr
    r = cli("--help", cwd=tmp_path)
    assert r.returncode == 0 and "model=" in r.stdout and "front=" in r.stdout


@pytest.mark.parametrize(
    ("n_jobs", "signum"),
    [("1", signal.SIGINT), ("2", signal.SIGINT), ("2", signal.SIGTERM)],
    ids=["ctrl-c-1", "ctrl-c-2", "sigterm-2"],
)
def test_sigint_keeps_finished_images_and_the_rerun_completes(tmp_path, real_model, n_jobs, signum):
    """A Ctrl-C, or a SIGTERM to the process (``kill``, a scheduler's time limit), stops the
    batch: every finished image is kept whole, it exits 130 (143 for SIGTERM) and the same
    command run again segments only the rest."""
    n = 8
    d = picture_folder(tmp_path / "imgs", n)
    out = tmp_path / "out"
    args = [
        sys.executable,
        "-m",
        "furniseg.predict",
        f"model={real_model}",
        f"input={d}",
        f"out={out}",
        f"n_jobs={n_jobs}",
    ]
    proc = subprocess.Popen(
        args,
        cwd=tmp_path,
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a user's Ctrl-C: Python ignores SIGINT for good when it starts with it ignored,
        # which is how a test run started under `time` or `nohup ... &` leaves it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if len(list((out / "elements").glob("*.json"))) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "finished before it could be interrupted"
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    term = signum == signal.SIGTERM
    assert proc.returncode == (143 if term else 130), stderr
    done = sorted(p.stem for p in (out / "elements").glob("*.json"))
    assert 2 <= len(done) < n, "the interrupt should land mid-folder"
    stopped = "terminated" if term else "interrupted"
    assert f"{stopped}: {len(done)} of {n} images done" in stderr
    assert not list(out.rglob("*.tmp"))
    for p in (out / "elements").glob("*.json"):
        json.loads(p.read_text())  # every kept record is whole
    coco = json.loads((out / "predictions_coco.json").read_text())
    images = json.loads((out / "images.json").read_text())["images"]
    assert sorted(Path(im["file_name"]).stem for im in images) == done
    assert {r["image_id"] for r in coco} <= {im["id"] for im in images}
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "elements").iterdir()}
    r = cli(f"model={real_model}", f"input={d}", f"out={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"{n} of {n} images segmented, {len(done)} already done" in r.stdout
    assert len(list((out / "elements").glob("*.json"))) == n
    assert all((out / "elements" / k).stat().st_mtime_ns == v for k, v in mtimes.items())
    images = json.loads((out / "images.json").read_text())["images"]
    assert len(images) == n


def _metrics_without_time(m: dict[str, float]) -> dict[str, float]:
    return {k: v for k, v in m.items() if not k.startswith("time/")}


@pytest.mark.slow
def test_round_trip_train_full_then_predict_a_new_set(tmp_path, monkeypatch):
    """Train on 12 built-in images with protocol=full, predict a separately generated set
    by run id, and get exactly the metrics of (a) evaluating that set in-process with the
    loaded model and (b) the experiment's own evaluation of it (protocol=transfer)."""
    from furniseg.app.experiment import score_prediction
    from furniseg.app.model import load_model
    from furniseg.core import evaluation as ev
    from furniseg.data.coco import load_dataset

    fast = ["optimizer.steps_per_temp=100", "optimizer.alpha=0.9", "data.n=12"]
    r = cli("+energy=full", "protocol=full", *fast, cwd=tmp_path, module="furniseg")
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    (run_id,) = [ln.split()[-1] for ln in lines if ln.startswith("MLflow run: ")]
    assert len(run_id) == 32
    # it says where the model is and how to segment new images with it
    assert f"model: {tmp_path / 'runs' / 'models' / run_id}" in lines
    assert lines[-1].startswith("segment your own images: python -m furniseg.predict model=")
    r = cli(f"out={tmp_path / 'newset'}", "n=4", "seed=7", cwd=tmp_path, module="furniseg.datagen")
    assert r.returncode == 0, r.stderr
    r = cli(
        f"model={run_id}", f"input={tmp_path / 'newset'}", f"out={tmp_path / 'pred'}", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    predicted = json.loads((tmp_path / "pred" / "metrics.json").read_text())
    assert predicted["structure/recall"] > 0  # a trained model finds something

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    pipe = load_model(run_id)
    counts = ev.Counts()
    for s in load_dataset(tmp_path / "newset"):
        counts += score_prediction(s, pipe.predict(s), pipe)
    assert _metrics_without_time(predicted) == _metrics_without_time(ev.metrics(counts))

    r = cli(
        "+energy=full",
        "protocol=transfer",
        *fast,
        "test_data=coco",
        f"test_data.root={tmp_path / 'newset'}",
        cwd=tmp_path,
        module="furniseg",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    transfer_id = r.stdout.strip().splitlines()[-1].split()[-1]
    own = json.loads((tmp_path / "runs" / "outputs" / transfer_id / "metrics.json").read_text())
    for key, value in _metrics_without_time(predicted).items():
        assert own[key] == pytest.approx(value, abs=1e-12), key
    model_dir = Path(pipe.model_dir_)
    assert sum(f.stat().st_size for f in model_dir.iterdir()) < 100 * 2**20
    assert (model_dir / "model.json").is_file()


def test_an_interrupt_just_after_a_record_is_written_still_lists_that_image(
    tmp_path, real_model, monkeypatch
):
    """The interrupt can land between an image's record reaching the disk and the batch
    keeping it. That image is done (a rerun skips it), so images.json and the COCO results
    list it too: what is on disk and what the folder's index says agree."""
    from furniseg.predict import outputs

    out = tmp_path / "out"
    write = outputs.Writer.write
    calls = []

    def write_then_interrupt(self, *a, **k):
        rec = write(self, *a, **k)
        calls.append(rec["file_name"])
        if len(calls) == 2:
            raise KeyboardInterrupt  # the record is on disk, the batch has not kept it
        return rec

    monkeypatch.setattr(outputs.Writer, "write", write_then_interrupt)
    images = _stopped_after_two_of_three(tmp_path, real_model, out)
    assert sorted(Path(im["file_name"]).stem for im in images) == ["img00", "img01"]


def _stopped_after_two_of_three(tmp_path: Path, real_model: Path, out: Path) -> list[dict]:
    """Run predict_batch in this process on three pictures, with an interrupt the caller has
    injected into the second image; check it stops with two done; images.json's entries."""
    import io

    from furniseg.predict.run import KEYS, predict_batch

    d = picture_folder(tmp_path / "imgs", 3)
    args = {**KEYS, "model": str(real_model), "input": str(d), "out": str(out), "n_jobs": "1"}
    err = io.StringIO()
    assert predict_batch(args, io.StringIO(), err) == 130
    assert sorted(p.stem for p in (out / "elements").glob("*.json")) == ["img00", "img01"]
    assert "interrupted: 2 of 3 images done" in err.getvalue()
    return json.loads((out / "images.json").read_text())["images"]


def test_an_interrupt_inside_the_index_rewrite_still_lists_that_image(
    tmp_path, real_model, monkeypatch
):
    """The interrupt can also land after an image is kept but before the folder's index is
    rewritten for it (images.json and the COCO results one image short: CI saw it with
    ``n_jobs=2``). The stop rewrites the index, so disk and index agree, no .tmp left."""
    from furniseg.predict import outputs

    out = tmp_path / "out"
    flush = outputs.Writer.flush
    calls = []

    def interrupt_the_second_flush(self, items):
        calls.append(len(self.records))
        if len(calls) == 2:
            (out / "images.json.tmp").write_text("{")  # half-written when the signal lands
            raise KeyboardInterrupt
        return flush(self, items)

    monkeypatch.setattr(outputs.Writer, "flush", interrupt_the_second_flush)
    images = _stopped_after_two_of_three(tmp_path, real_model, out)
    assert sorted(Path(im["file_name"]).stem for im in images) == ["img00", "img01"]
    coco = json.loads((out / "predictions_coco.json").read_text())
    assert {r["image_id"] for r in coco} <= {im["id"] for im in images}
    assert not list(out.rglob("*.tmp"))


@pytest.mark.slow
@pytest.mark.parametrize("when", ["start", "mid"])
def test_a_worker_killed_ends_the_batch_with_exit_1_and_keeps_its_images(
    tmp_path, real_model, when
):
    """A worker of ``n_jobs=2`` killed while it starts, or after images are done: the batch
    ends at once with exit 1 and one line naming the worker, every finished image kept and
    listed in the folder's index, and the same command run again finishes the rest."""
    from procs import SPAWNED, ended_failed, kill_a_worker, start

    # records are written in input order: with few images, a worker slow on the first one
    # can let the other finish the rest before the first record (the kill's cue) appears
    n = 16
    d = picture_folder(tmp_path / "imgs", n)
    out = tmp_path / "out"
    args = [f"model={real_model}", f"input={d}", f"out={out}"]
    proc = start([*args, "n_jobs=2"], tmp_path, module="furniseg.predict")
    t0 = time.time()
    ready = (out, "elements/*.json")
    victim = kill_a_worker(proc, SPAWNED, when, ready if when == "mid" else None)
    line = ended_failed(proc, t0)
    assert f"pid {victim}, killed by SIGKILL" in line and "rerun the same command" in line, line
    done = sorted(p.stem for p in (out / "elements").glob("*.json"))
    assert len(done) < n
    if when == "mid":
        assert done
    assert f"{len(done)} of {n} images done" in line
    images = json.loads((out / "images.json").read_text())["images"] if done else []
    assert sorted(Path(im["file_name"]).stem for im in images) == done
    r = cli(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    again = f", {len(done)} already done" if done else ""
    assert f"{n} of {n} images segmented{again} -> " in r.stdout
