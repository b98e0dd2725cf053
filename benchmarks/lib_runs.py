"""Running the real ``python -m furniseg`` command from a benchmark, in a folder of its own."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path


def run_furniseg(cwd: Path, args: list[str]) -> dict[str, float]:
    """``python -m furniseg ARGS`` in ``cwd`` (its own MLflow store and outputs); the run's
    metrics (``metrics.json``). A failed run stops the benchmark with its stderr's end."""
    cwd.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "furniseg", *args]
    print("$", " ".join(cmd[1:]), flush=True)
    env = os.environ | {"MLFLOW_DISABLE_TELEMETRY": "true", "DO_NOT_TRACK": "true"}
    env.pop("MLFLOW_TRACKING_URI", None)  # the caller's server must not receive these runs
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"furniseg failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    (metrics,) = (cwd / "runs" / "outputs").glob("*/metrics.json")
    return json.loads(metrics.read_text())
