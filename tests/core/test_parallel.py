"""Worker pools never leave the parent waiting: a worker that dies at start or mid-job ends
the map with WorkerDied in bounded time; pools started inside a joblib worker work; what
n_jobs=-1 means in a sweep job."""

from __future__ import annotations

import os
import re
import signal
import time

import pytest

from furniseg.app.parallel import (
    JOB_CORES_ENV,
    WorkerDied,
    cores_per_job,
    ordered_map,
    resolve_n_jobs,
    worker_death,
)

BIG = b"x" * 2_000_000  # far more than a pipe holds (64 KiB)


class _DiesOnLoad:
    """Held by the workers: unpickling it ends the worker at once (exit code 3), as a
    worker killed while it starts."""

    def __reduce__(self):
        return (os._exit, (3,))


def _len(held, i):
    return len(held[1]) + i


def _die_on(held, i, victim):
    if i == victim:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return i


def test_results_in_order_from_workers_holding_a_large_object() -> None:
    out = list(ordered_map(_len, (None, BIG), [(i,) for i in range(5)], 2))
    assert out == [len(BIG) + i for i in range(5)]


def test_a_worker_that_dies_at_start_ends_the_map() -> None:
    t0 = time.monotonic()
    with pytest.raises(WorkerDied, match=r"exited with code 3\) with image [12] of 4 in") as err:
        list(ordered_map(_len, (_DiesOnLoad(), BIG), [(i,) for i in range(4)], 2, what="image"))
    assert time.monotonic() - t0 < 60
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("finish_in_hand", [True, False])
def test_a_worker_killed_mid_job_ends_the_map(finish_in_hand: bool) -> None:
    got = []
    t0 = time.monotonic()
    with pytest.raises(WorkerDied, match=r"killed by SIGKILL\) with fold 4 of 6 in hand") as err:
        for r in ordered_map(
            _die_on, (None, BIG), [(i, 3) for i in range(6)], 2, finish_in_hand, what="fold"
        ):
            got.append(r)
    assert time.monotonic() - t0 < 60
    # the results before the death, in order
    assert got == list(range(len(got))) and len(got) <= 3
    assert re.search(r"in hand; [2-5] of 6 finished before it$", str(err.value)), err.value
    assert worker_death(err.value) == str(err.value)


def _nested(i: int) -> list[int]:
    return list(ordered_map(_len, (None, BIG), [(i,), (i + 1,)], 2))


def test_a_pool_inside_a_joblib_worker_starts() -> None:
    """A joblib launcher's jobs run in loky workers, whose start method ('loky') a plain
    spawned child cannot find: it died at start and the worker hung in the write."""
    from joblib import Parallel, delayed

    out = Parallel(n_jobs=2, timeout=120)(delayed(_nested)(i) for i in range(2))
    assert out == [[len(BIG), len(BIG) + 1], [len(BIG) + 1, len(BIG) + 2]]


def test_worker_death_reads_joblibs_broken_pool() -> None:
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    exc = TerminatedWorkerError(
        "A worker process managed by the executor was unexpectedly terminated.\n\n"
        "The exit codes of the workers are {SIGKILL(-9)}"
    )
    assert worker_death(exc) == (
        "a worker process died (exit codes {SIGKILL(-9)}); the run cannot go on without it"
    )
    assert worker_death(ValueError("x")) is None


def test_n_jobs_minus_one_is_the_jobs_share(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(JOB_CORES_ENV, raising=False)
    assert resolve_n_jobs(3) == 3
    all_cores = resolve_n_jobs(-1)
    assert all_cores >= 1 and resolve_n_jobs(-2) == max(1, all_cores - 1)
    monkeypatch.setenv(JOB_CORES_ENV, "3")
    assert (resolve_n_jobs(-1), resolve_n_jobs(-2), resolve_n_jobs(5)) == (3, 2, 5)
    with pytest.raises(ValueError, match="n_jobs=0"):
        resolve_n_jobs(0)


JOBLIB = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
LOCAL = "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher"
SLURM = "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
RAY = "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"
BASIC = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"


@pytest.mark.parametrize(
    ("launcher", "jobs", "cores", "share"),
    [
        ({"_target_": BASIC}, 4, 8, None),  # one job at a time: every core
        ({"_target_": SLURM}, 4, 8, None),  # the allocation is what the job sees
        ({"_target_": JOBLIB, "n_jobs": 2}, 6, 8, 4),
        ({"_target_": JOBLIB, "n_jobs": -1}, 2, 8, 4),  # 2 jobs: no more at once
        ({"_target_": JOBLIB, "n_jobs": -1}, 6, 2, 1),
        ({"_target_": JOBLIB, "n_jobs": -1}, None, 8, 1),
        ({"_target_": LOCAL}, 2, 8, 4),  # submitit_local starts every job at once
        ({"_target_": LOCAL, "cpus_per_task": 3}, 2, 8, 3),
        ({"_target_": RAY}, 3, 2, 1),
        ({"_target_": RAY, "ray": {"remote": {"num_cpus": 2}}}, 3, 8, 2),
        ({"_target_": "someone.else.Launcher"}, 3, 8, 1),
    ],
)
def test_cores_per_job(launcher: dict, jobs: int | None, cores: int, share: int | None) -> None:
    assert cores_per_job(launcher, jobs, cores) == share
