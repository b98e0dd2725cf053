"""The interrupts: Ctrl-C (SIGINT, exit 130) and SIGTERM (exit 143), which a batch scheduler
sends at a job's time limit and ``kill`` sends by default; and the child processes a stop must
reach (a sweep's workers)."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from types import FrameType


def chain(exc: BaseException | None) -> Iterator[BaseException]:
    """``exc``, then the error it was raised from or while handling, and so on (each once)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        yield exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__


def interrupt_in(exc: BaseException) -> bool:
    """True when ``exc`` is, or was raised while handling, a KeyboardInterrupt. A Ctrl-C that
    lands inside compiled (numba) code surfaces as a SystemError ("... returned a result with
    an exception set") chained to the KeyboardInterrupt, not as the interrupt itself."""
    return any(isinstance(x, KeyboardInterrupt) for x in chain(exc))


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as an interrupt, so that it takes every path a
    Ctrl-C takes: worker processes stopped, finished images kept, the MLflow run KILLED."""


_TERMINATED = False
_INTERRUPTED = False  # a SIGINT taken over by :func:`stop_once_on_sigint` has arrived


def _raise_terminated(signum: int, frame: FrameType | None, forward: bool = False) -> None:
    """SIGTERM: :class:`Terminated` here; with ``forward`` (a sweep's launching process),
    first passed on to the worker processes and waited for (:func:`_stop_workers`)."""
    global _TERMINATED
    if _TERMINATED or _INTERRUPTED:
        return  # a second stop signal while stopping: let the first one finish the clean-up
    _TERMINATED = True
    if forward:
        _stop_workers()
    raise Terminated(f"terminated (signal {signum})")


#: set by a sweep whose jobs run in worker processes (joblib) to the launching process's pid:
#: a worker whose job an interrupt stopped exits instead of taking the launcher's next job
WORKER_OF_ENV = "FURNISEG_SWEEP_WORKERS_OF"

#: seconds a sweep's launching process waits, after a SIGTERM or SIGINT, for the workers it
#: passed the signal on to (each ends its job's MLflow run KILLED and keeps its finished
#: images, in a second or two) before the launcher kills what is left; Slurm's default
#: KillWait, between its SIGTERM and its SIGKILL, is 30 s
FORWARD_GRACE_S = 20.0


#: set by such a sweep's launching process to a folder of its own: a worker whose job a stop
#: has ended leaves a file named by its pid there (:func:`wait_for_fellow_workers`)
STOPPED_DIR_ENV = "FURNISEG_SWEEP_STOPPED_DIR"


def children_of(pid: int) -> list[int]:
    """The child processes of ``pid``, zombies included (Linux ``/proc``; elsewhere, none)."""
    pids: list[int] = []
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return []
    for task in tasks:
        try:
            pids += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            continue
    return list(dict.fromkeys(pids))


def child_processes(parent: int | None = None) -> list[int]:
    """The live child processes of ``parent`` (this process by default), the resource trackers
    of multiprocessing and loky left out (they hold no work and exit when their parent closes
    their pipe)."""
    out = []
    for pid in children_of(os.getpid() if parent is None else parent):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"resource_tracker" not in cmd and running(pid):
            out.append(pid)
    return out


def running(pid: int) -> bool:
    """True while ``pid`` runs: a zombie (exited, not yet reaped) does not."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _stop_workers() -> None:
    """SIGTERM passed on to this process's workers, which stop their jobs as a SIGTERM of
    their own does; back once they have exited, or after :data:`FORWARD_GRACE_S`."""
    workers = child_processes()
    for pid in workers:
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + FORWARD_GRACE_S
    while time.monotonic() < deadline and any(running(p) for p in workers):
        time.sleep(0.05)


@contextmanager
def stop_on_sigterm(forward: bool = False) -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in this process; the previous
    handler is restored after it. Only a SIGTERM that would kill the process (the default
    action) is taken over: outside the main thread (signal handlers can only be set there),
    when SIGTERM is ignored, or when a launcher has a handler of its own -- submitit's jobs
    log and bypass it, since Slurm sends SIGTERM ahead of a preemption it requeues after --
    the block runs as it would without it.

    ``forward``: first pass the signal on to this process's workers and wait for them
    (:func:`_stop_workers`); for a launcher that runs the jobs in child processes
    (joblib), where ``kill PID`` reaches the launching process alone."""
    with _taken_over(signal.SIGTERM, signal.SIG_DFL, partial(_raise_terminated, forward=forward)):
        yield


@contextmanager
def _taken_over(sig: int, default: object, handler: Callable[..., None]) -> Iterator[None]:
    """``handler`` for ``sig`` within the block, the previous handler back after it; only in
    the main thread (where signal handlers can be set) and only when ``sig`` has its
    ``default`` handler, else the block runs as it would without it."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(sig) is not default
    ):
        yield
        return
    previous = signal.signal(sig, handler)
    try:
        yield
    finally:
        signal.signal(sig, previous)


def _raise_interrupted(signum: int, frame: FrameType | None, forward: bool = False) -> None:
    """SIGINT: KeyboardInterrupt, as Python's own handler raises, but once: a later SIGINT or
    SIGTERM is ignored, so that the clean-up the first one started runs to its end. With
    ``forward`` (a sweep's launching process) the workers are stopped first and waited for
    (:func:`_stop_workers`), and a second Ctrl-C stops the waiting."""
    global _INTERRUPTED
    if _INTERRUPTED or _TERMINATED:
        if forward:
            raise KeyboardInterrupt("interrupted again while stopping the workers")
        return
    _INTERRUPTED = True
    if forward:
        _stop_workers()
    raise KeyboardInterrupt


@contextmanager
def stop_once_on_sigint(forward: bool = False) -> Iterator[None]:
    """Within the block, in a sweep's processes only, SIGINT raises KeyboardInterrupt once
    (:func:`_raise_interrupted`); elsewhere, or when SIGINT does not have Python's default
    handler, the block runs as it would without it.

    A Ctrl-C reaches the whole process group, and a joblib sweep's launching process passes
    the stop on to its workers as well: a worker (:func:`in_sweep_worker`) must not let that
    second signal cut its job's clean-up short. ``forward`` (the launching process): pass the
    SIGINT on first, as SIGTERM is (:func:`stop_on_sigterm`) -- ``kill -INT PID`` reaches the
    launching process alone, and its launcher would otherwise kill the workers mid-job."""
    if not (forward or in_sweep_worker()):
        yield
        return
    handler = partial(_raise_interrupted, forward=forward)
    with _taken_over(signal.SIGINT, signal.default_int_handler, handler):
        yield


def in_sweep_worker() -> bool:
    """True in a worker process of a sweep whose launcher runs jobs in child processes."""
    pid = os.environ.get(WORKER_OF_ENV)
    return pid is not None and pid != str(os.getpid())


def terminated(exc: BaseException | None = None) -> bool:
    """True when this process has received a SIGTERM (or ``exc``'s chain holds one). An error
    that surfaces after it -- a worker the same signal killed, say -- is part of the stop."""
    return _TERMINATED or any(isinstance(x, Terminated) for x in chain(exc))


def wait_for_fellow_workers() -> None:
    """In a sweep's worker whose job a stop has ended (its clean-up done): say so, and wait
    until every other worker of the launching process has said so too or exited, for at most
    :data:`FORWARD_GRACE_S`. The launcher's pool (loky) kills every remaining worker with
    SIGKILL as soon as one exits, so a worker that exited at once would cut short the
    clean-up of a job still stopping beside it (its finished images left unmerged in
    ``parts/``, its run never ended by itself)."""
    folder, launcher = os.environ.get(STOPPED_DIR_ENV), os.environ.get(WORKER_OF_ENV)
    if not folder or not launcher or not launcher.isdigit():
        return
    me = os.getpid()
    try:
        (Path(folder) / str(me)).touch()
    except OSError:
        return  # the launching process has gone, and its folder with it
    deadline = time.monotonic() + FORWARD_GRACE_S
    while time.monotonic() < deadline:
        fellows = [p for p in child_processes(int(launcher)) if p != me]
        if all((Path(folder) / str(p)).exists() for p in fellows):
            return
        time.sleep(0.05)
