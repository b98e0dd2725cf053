"""How a joblib sweep stops: a 6-preset sweep (2 workers) is started on a fresh local MLflow
store and, once a job is segmenting its test images, stopped one of three ways; printed per
way: the exit code, the seconds from the signal to the exit, every run's status, the runs
left with unmerged ``parts/`` and the sweep's worker processes still alive 3 s later.

    python benchmarks/bench_stop.py [--how term,int,ctrl-c] [--n 8]

``term`` is ``kill PID`` (SIGTERM to the launching process alone), ``int`` is ``kill -INT
PID``, ``ctrl-c`` is SIGINT to the sweep's whole process group, as a terminal sends it.
What a user should see: exit 143 / 130 / 130 in a second or two, every run KILLED (or
FINISHED, for a job done before the signal), no ``parts/`` left (each stopped job's finished
images are in its ``predictions.jsonl``) and no process left. ``tests/test_sweeps.py``
asserts the same; this prints the figures.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from furniseg.app.signals import children_of, running

PRESETS = "full,cover,overlap,weight,state_size,label_smoothing"
QUICK = ["protocol.folds=2", "edges=canny", "weighting=shape_only", "augment=none"]
SIGNALS = {"term": "kill -TERM PID", "int": "kill -INT PID", "ctrl-c": "SIGINT to the group"}


def stop_once_segmenting(cwd: Path, data: Path, how: str) -> dict[str, object]:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env.update(MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", PYTHONWARNINGS="ignore")
    args = [sys.executable, "-m", "furniseg", "-m", f"+energy={PRESETS}", "data=coco"]
    args += [f"data.root={data}", *QUICK, "artifacts.overlays=2", "n_jobs=1"]
    proc = subprocess.Popen(
        [*args, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, for the Ctrl-C
        # a shell's background job ignores SIGINT, and the sweep would inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    outputs = cwd / "runs" / "outputs"
    while proc.poll() is None and not any(
        p.stat().st_size for p in outputs.glob("*/parts/fold*.jsonl")
    ):
        time.sleep(0.05)
    if proc.poll() is not None:
        raise SystemExit(f"{how}: the sweep ended (exit {proc.returncode}) before a job segmented")
    workers = children_of(proc.pid)  # joblib's workers (and the resource trackers)
    t0 = time.perf_counter()
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGTERM if how == "term" else signal.SIGINT)
    proc.communicate()
    seconds = time.perf_counter() - t0
    time.sleep(3.0)  # what is still alive after that is left over
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{cwd / 'runs' / 'mlflow.db'}")
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()])
    return {
        "exit": proc.returncode,
        "seconds": seconds,
        "states": sorted(r.info.status for r in runs),
        "parts_left": sum((outputs / r.info.run_id / "parts").exists() for r in runs),
        "processes_left": sum(running(w) for w in workers),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--how", default="term,int,ctrl-c")
    ap.add_argument("--n", type=int, default=8, help="images of the generated dataset")
    a = ap.parse_args()
    ways = a.how.split(",")
    if unknown := [w for w in ways if w not in SIGNALS]:
        raise SystemExit(f"--how: unknown {unknown}; allowed: {', '.join(SIGNALS)}")
    from furniseg.data.cache import generate_to
    from furniseg.data.params import GeneratorParams

    with tempfile.TemporaryDirectory(prefix="furniseg-bench-stop-") as tmp:
        data = generate_to(Path(tmp) / "data", GeneratorParams(n=a.n, seed=0), progress=False)
        print("| signal | exit | signal to exit | runs | runs with parts/ left | processes left |")
        print("| --- | --- | --- | --- | --- | --- |")
        for how in ways:
            cwd = Path(tmp) / how
            cwd.mkdir()
            r = stop_once_segmenting(cwd, data, how)
            states = ", ".join(f"{r['states'].count(s)} {s}" for s in sorted(set(r["states"])))
            print(
                f"| {SIGNALS[how]} | {r['exit']} | {r['seconds']:.1f} s | {states} "
                f"| {r['parts_left']} | {r['processes_left']} |"
            )


if __name__ == "__main__":
    main()
