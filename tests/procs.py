"""Helpers of the tests that kill a run's worker processes: find them in /proc by what they
run, and check that the run then failed as it should (exit 1, one error line)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from furniseg.app.signals import children_of

SPAWNED = b"spawn_main"  # the standard library's spawned workers (folds, images)
LOKY = b"popen_loky_posix"  # joblib's workers (training)


def env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env.update(MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", PYTHONWARNINGS="ignore")
    return env


def workers(pid: int, kind: bytes) -> list[int]:
    out = []
    for child in children_of(pid):
        try:
            if kind in Path(f"/proc/{child}/cmdline").read_bytes():
                out.append(child)
        except OSError:
            continue
    return out


def cpu_s(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def kill_a_worker(
    proc: subprocess.Popen, kind: bytes, when: str, ready: tuple[Path, str] | None = None
) -> int:
    """SIGKILL the first worker of ``kind`` the run starts: at once (``start``: it is still
    importing), or once it has done work (``mid``: a second of CPU, and a non-empty file
    matching ``ready`` = (folder, glob pattern))."""
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        for w in workers(proc.pid, kind):
            if when == "start" or (
                cpu_s(w) > 1.0
                and (ready is None or any(p.stat().st_size for p in ready[0].glob(ready[1])))
            ):
                os.kill(w, signal.SIGKILL)
                return w
        time.sleep(0.01)
    raise AssertionError(f"no worker to kill; the run ended with {proc.poll()}")


def start(args: list[str], cwd: Path, module: str = "furniseg") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def ended_failed(proc: subprocess.Popen, t0: float) -> str:
    _, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 1, stderr[-3000:]
    assert time.time() - t0 < 180
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, stderr[-3000:]
    assert "a worker process died" in errors[0] and "Traceback" not in stderr, stderr[-3000:]
    return errors[0]
