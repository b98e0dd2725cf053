"""Worker processes: an ordered map over workers that each hold one large object (a fitted
pipeline, a fold's dataset) for the whole map, and what ``n_jobs`` means where it runs.

Workers are *spawned* (a fresh interpreter: the parent's threads and compiled state are not
forked) and ignore Ctrl-C, which the parent turns into stopping the map: jobs not yet
started are dropped and the ones in hand finish before the parent goes on (images: a second
at most), or, for long jobs (``finish_in_hand=False``: whole folds), the workers are
terminated at once -- also when a job fails, so that the error surfaces without waiting.

A worker that dies (killed, out of memory, a crash in compiled code), while the pool starts
or later, never leaves the parent waiting: the map raises :class:`WorkerDied`, which names
the worker, how it ended and the job it had. Two things make that hold:

- the held object reaches the workers through a file, not through the pipe a spawned
  process reads its start-up data from: CPython writes that data while it still holds the
  pipe's read end itself, so a child that died before reading it all left the parent
  blocked for ever in the write once the data outgrew the pipe (64 KiB);
- inside a process whose start method is not one of the standard library's (a joblib
  launcher's worker: ``loky``), the workers are spawned with the global start method set to
  ``spawn``: a spawned child sets the start method its parent names, and a child of a loky
  worker cannot find ``loky`` ("cannot find context for 'loky'") and dies at start.

``n_jobs`` (:func:`resolve_n_jobs`): a positive number is taken as it is; ``-1`` is every
core this process may use (``-2`` all but one, as in joblib). In a sweep whose launcher runs
several jobs side by side on this machine, the sweep's launching process shares the cores
out (:func:`cores_per_job`) and a job's ``-1`` is its share.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import tempfile
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context
from multiprocessing.connection import Connection, wait
from multiprocessing.reduction import ForkingPickler
from typing import Any

from joblib import cpu_count

from furniseg.app.signals import chain

#: the cores each job of a sweep may use, set by the sweep's launching process
#: (:class:`furniseg.app.sweep.SweepCallback`) for a launcher that runs jobs side by side
JOB_CORES_ENV = "FURNISEG_JOB_CORES"
#: the number of jobs in the sweep being launched, set by ``python -m furniseg -m`` before
#: Hydra starts, so that the cores are shared among the jobs there are, not the launcher's cap
SWEEP_JOBS_ENV = "FURNISEG_SWEEP_JOBS"

_STDLIB_START_METHODS = ("fork", "spawn", "forkserver")


class WorkerDied(RuntimeError):
    """A worker process ended while it had, or was about to take, a job: the run fails
    (exit 1) with this one line rather than wait for a result that cannot come."""


def worker_death(exc: BaseException) -> str | None:
    """One line for an error that is a worker process's death (:class:`WorkerDied`, or the
    broken pool of joblib's or the standard library's executor, the training's), else None."""
    for x in chain(exc):
        if isinstance(x, WorkerDied):
            return str(x)
        if isinstance(x, BrokenProcessPool):
            text = " ".join(str(x).split())
            codes = text.rsplit("The exit codes of the workers are", 1)
            how = f" (exit codes {codes[1].strip()})" if len(codes) == 2 else ""
            return f"a worker process died{how}; the run cannot go on without it"
    return None


def usable_cores() -> int:
    """The cores this process may use: its CPU affinity and cgroup quota (what a batch
    scheduler allocated), else the machine's."""
    return max(1, int(cpu_count()))


def resolve_n_jobs(n_jobs: int) -> int:
    """``n_jobs`` as a number of workers: positive as given; negative as joblib counts
    (-1 every core, -2 all but one) over the cores this job has -- its share in a sweep whose
    launcher runs jobs side by side (:data:`JOB_CORES_ENV`), else :func:`usable_cores`."""
    n = int(n_jobs)
    if n == 0:
        raise ValueError("n_jobs=0 has no meaning: 1 for this process only, -1 for every core")
    if n > 0:
        return n
    share = os.environ.get(JOB_CORES_ENV)
    cores = int(share) if share and share.isdigit() and int(share) > 0 else usable_cores()
    return _counted(n, cores)


def _counted(n: int, cores: int) -> int:
    """A non-zero ``n`` as joblib counts workers over ``cores``: positive as given, -1 every
    core, -2 all but one, at least 1."""
    return n if n > 0 else max(1, cores + 1 + n)


def cores_per_job(launcher: Mapping[str, Any], sweep_jobs: int | None, cores: int) -> int | None:
    """The cores each job of a sweep may use, for ``n_jobs=-1``; None where a job may use
    every core it sees: the basic launcher (one job at a time, in the launching process) and
    submitit on Slurm (a job sees the CPUs its allocation gave it).

    Side by side on this machine: joblib runs ``hydra.launcher.n_jobs`` jobs at once;
    submitit_local every job at once (``cpus_per_task``, when set, is each job's share);
    ray as many as it has CPUs (``ray.remote.num_cpus``, when set, is each job's share);
    a launcher furniseg does not know gets 1 core a job. The cores are shared among the
    jobs running at once (``sweep_jobs`` when fewer), at least one each."""
    target = str(launcher.get("_target_") or "").lower()
    if not target or "basiclauncher" in target or "basic_launcher" in target:
        return None
    at_once: int
    if "joblib" in target:
        at_once = _counted(int(launcher.get("n_jobs") or -1), cores)
    elif "submitit" in target:
        if "local" not in target:
            return None
        if launcher.get("cpus_per_task"):
            return max(1, int(launcher["cpus_per_task"]))
        at_once = sweep_jobs or cores
    elif "ray" in target:
        remote = (launcher.get("ray") or {}).get("remote") or {}
        if remote.get("num_cpus"):
            return max(1, int(remote["num_cpus"]))
        at_once = cores
    else:
        return 1
    if sweep_jobs:
        at_once = min(at_once, sweep_jobs)
    return max(1, cores // max(1, at_once))


class RemoteTraceback(Exception):
    """The traceback of an error raised in a worker, as the ``__cause__`` of that error."""

    def __init__(self, tb: str) -> None:
        super().__init__(tb)
        self.tb = tb

    def __str__(self) -> str:
        return f"\n{self.tb}"


def _serve(conn: Connection, path: str) -> None:
    """A worker: load the held object, then run jobs until told to stop (None) or until
    the parent is gone. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with open(path, "rb") as f:
        held = pickle.load(f)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        i, fn, args = msg
        try:
            out: tuple[Any, ...] = (i, True, fn(held, *args))
        except BaseException as exc:
            tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
            out = (i, False, exc, tb)
        try:
            conn.send(out)
        except Exception as exc:  # a result or an error that does not pickle
            conn.send((i, False, RuntimeError(f"{type(exc).__name__}: {exc}"), ""))


@contextmanager
def _stdlib_start_method() -> Iterator[None]:
    """The global start method is a standard library one within the block (see the module's
    docstring): a spawned child sets the start method its parent's global one names."""
    current = multiprocessing.get_start_method(allow_none=True)
    if current is None or current in _STDLIB_START_METHODS:
        yield
        return
    multiprocessing.set_start_method("spawn", force=True)
    try:
        yield
    finally:
        multiprocessing.set_start_method(current, force=True)


def _how_it_ended(code: int | None) -> str:
    if code is None:
        return "ended"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class _Workers:
    """``n`` spawned worker processes, each with its own pipe and at most one job in hand, so
    that the parent always knows which job a worker had and never blocks on one: it waits on
    the pipes and on the processes' sentinels at once, and a sentinel that fires is a death."""

    def __init__(self, n: int, path: str, what: str, total: int) -> None:
        self.what, self.total = what, total
        self.procs: list[Any] = []
        self.conns: list[Connection] = []
        self.job: dict[int, int] = {}  # worker -> the job it has in hand
        self.finished = 0  # jobs whose results came back
        ctx = get_context("spawn")
        with _stdlib_start_method():
            for k in range(n):
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(child, path), name=f"furniseg-{k}")
                try:
                    proc.start()
                except Exception as exc:  # e.g. no memory left to start a process
                    parent.close()
                    self.stop(now=True)
                    raise WorkerDied(
                        f"a worker process could not start ({type(exc).__name__}: {exc})"
                    ) from exc
                finally:
                    child.close()  # the worker's end: its copy is the worker's now
                self.procs.append(proc)
                self.conns.append(parent)

    def idle(self) -> list[int]:
        return [k for k in range(len(self.procs)) if k not in self.job]

    def give(self, k: int, i: int, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        self.job[k] = i
        try:
            self.conns[k].send((i, fn, args))
        except (BrokenPipeError, ConnectionResetError, EOFError):
            raise self.died(k) from None

    def died(self, k: int) -> WorkerDied:
        proc = self.procs[k]
        proc.join(timeout=2.0)  # its pipe closes as it exits, a moment before it is reaped
        how = _how_it_ended(proc.exitcode)
        had = self.job.get(k)
        job = f"{self.what} {had + 1} of {self.total}" if had is not None else "no job yet"
        return WorkerDied(
            f"a worker process died (pid {proc.pid}, {how}) with {job} in hand; "
            f"{self.finished} of {self.total} finished before it"
        )

    def results(self) -> Iterator[tuple[int, Any]]:
        """(job, result) for each worker that has finished its job, waiting for one; a job's
        error is raised here (its traceback as its cause), a worker's death as
        :class:`WorkerDied`."""
        busy = list(self.job)
        sentinels = {self.procs[k].sentinel: k for k in range(len(self.procs))}
        ready = set(wait([self.conns[k] for k in busy] + list(sentinels)))
        for k in busy:
            if self.conns[k] in ready:
                try:
                    msg = self.conns[k].recv()
                except (EOFError, OSError):
                    raise self.died(k) from None
                i = self.job.pop(k)
                self.finished += 1
                if not msg[1]:
                    exc = msg[2]
                    if msg[3]:
                        exc.__cause__ = RemoteTraceback(msg[3])
                    raise exc
                yield i, msg[2]
        for sentinel, k in sentinels.items():
            if sentinel in ready:
                raise self.died(k)

    def finish_in_hand(self) -> None:
        """Wait for the jobs in hand, their results dropped (a second Ctrl-C stops it)."""
        while self.job:
            for _ in self.results():
                pass

    def stop(self, now: bool) -> None:
        """End every worker: told to stop (``now``: terminated), then killed if it has not
        ended within a few seconds."""
        for k, proc in enumerate(self.procs):
            if now or k in self.job:
                proc.terminate()
            else:
                try:
                    self.conns[k].send(None)
                except OSError:
                    proc.terminate()
        for proc in self.procs:
            proc.join(timeout=5.0)
            if proc.exitcode is None:
                proc.kill()
                proc.join(timeout=5.0)
        for conn in self.conns:
            conn.close()


def ordered_map(
    fn: Callable[..., Any],
    held: Any,
    jobs: Sequence[tuple[Any, ...]],
    n_jobs: int,
    finish_in_hand: bool = True,
    what: str = "job",
) -> Iterator[Any]:
    """``fn(held, *job)`` for every job, in order, each as soon as it and those before it
    are done: in this process for ``n_jobs`` 1 (or fewer than two jobs), else in
    ``n_jobs`` worker processes (:func:`resolve_n_jobs`) that receive ``held`` once. ``fn``
    must be a module-level function. A worker that dies raises :class:`WorkerDied`, naming
    the ``what`` (e.g. "fold", "image") it had in hand."""
    n = min(resolve_n_jobs(n_jobs), len(jobs))
    if n <= 1:
        yield from (fn(held, *job) for job in jobs)
        return
    fd, path = tempfile.mkstemp(prefix="furniseg-held-", suffix=".pkl")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(ForkingPickler.dumps(held, pickle.HIGHEST_PROTOCOL))
        yield from _mapped(fn, path, jobs, n, finish_in_hand, what)
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass


def _mapped(
    fn: Callable[..., Any],
    path: str,
    jobs: Sequence[tuple[Any, ...]],
    n: int,
    finish_in_hand: bool,
    what: str,
) -> Iterator[Any]:
    workers = _Workers(n, path, what, len(jobs))
    now = True  # how the workers are stopped: at once, unless the map ended well
    done: dict[int, Any] = {}
    queued = 0  # jobs given out
    yielded = 0

    def give_out() -> None:
        nonlocal queued
        for k in workers.idle():
            if queued < len(jobs):
                workers.give(k, queued, fn, tuple(jobs[queued]))
                queued += 1

    try:
        give_out()
        while yielded < len(jobs):
            for i, result in workers.results():
                done[i] = result
            give_out()  # before the results go out: every worker keeps a job in hand
            while yielded in done:
                yield done.pop(yielded)
                yielded += 1
        now = False
    except WorkerDied:
        raise
    except BaseException:
        if finish_in_hand:
            try:
                workers.finish_in_hand()
                now = False
            except BaseException:
                pass
        raise
    finally:
        workers.stop(now)
