"""``tracking=server``: a real ``mlflow server`` on 127.0.0.1 (sqlite backend, one worker,
artifacts proxied into a temporary folder) takes a 4-job parallel sweep."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_sweeps import PRESETS, check_sweep  # tests/ is on sys.path (rootdir import mode)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until_up(url: str, proc: subprocess.Popen, timeout: float = 180) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"mlflow server exited with {proc.returncode}")
        try:
            with urllib.request.urlopen(url + "/health", timeout=2) as r:
                if r.status == 200:
                    return
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            pass
        time.sleep(0.5)
    raise TimeoutError(f"mlflow server at {url} did not answer within {timeout:.0f} s")


def stop(proc: subprocess.Popen) -> None:
    """SIGTERM to the server's whole process group (its worker too), SIGKILL if it lingers."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=15)
    except ProcessLookupError:
        pass


@pytest.fixture
def mlflow_server(tmp_path: Path) -> Iterator[str]:
    """A tracking server of our own: started here, always stopped, even when the test fails."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log = (tmp_path / "server.log").open("w")
    cmd = [
        sys.executable,
        "-m",
        "mlflow",
        "server",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--workers",
        "1",
        "--backend-store-uri",
        f"sqlite:///{tmp_path / 'server' / 'mlflow.db'}",
        "--artifacts-destination",
        str(tmp_path / "server" / "artifacts"),
    ]
    (tmp_path / "server").mkdir()
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "DO_NOT_TRACK": "true"}
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
    )
    try:
        wait_until_up(url, proc)
        yield url
    finally:
        stop(proc)
        log.close()


@pytest.mark.slow
def test_parallel_sweep_against_tracking_server(
    mlflow_server: str, tmp_path: Path, furniseg_cli, quick_overrides
) -> None:
    cwd = tmp_path / "work"
    cwd.mkdir()
    args = [
        "-m",
        "+energy=" + ",".join(PRESETS),
        *quick_overrides,
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "tracking=server",
        f"tracking.uri={mlflow_server}",
    ]
    proc = furniseg_cli(args, cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]
    cl, parent, children = check_sweep(mlflow_server, 4)
    assert sorted(c.data.tags["furniseg.choice.energy"] for c in children) == sorted(PRESETS)
    assert parent.data.tags["furniseg.launcher"] == "joblib"
    for c in children:  # artifacts went through the server into its artifact root
        names = {a.path for a in cl.list_artifacts(c.info.run_id)}
        assert {"metrics.json", "config.json", "predictions_coco.json"} <= names, names
    assert any((tmp_path / "server" / "artifacts").rglob("metrics.json"))
    assert not (cwd / "runs" / "mlflow.db").exists()  # nothing was logged locally
