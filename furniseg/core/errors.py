"""Errors a user can act on (both map to exit code 2 with one line on stderr, SPEC), and the
interrupts: Ctrl-C (SIGINT, exit 130) and SIGTERM (exit 143), which a batch scheduler sends
at a job's time limit and ``kill`` sends by default."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class FurnisegError(Exception):
    """Base class of the errors that are the user's to fix (bad input or bad config)."""

    exit_code = 2


class ConfigError(FurnisegError, ValueError):
    """A config key, value or plugin name is wrong; the message names the key and what is allowed."""


class InputError(FurnisegError, ValueError):
    """An input file is missing, unreadable or inconsistent; the message names the file."""


def interrupt_in(exc: BaseException) -> bool:
    """True when ``exc`` is, or was raised while handling, a KeyboardInterrupt. A Ctrl-C that
    lands inside compiled (numba) code surfaces as a SystemError ("... returned a result with
    an exception set") chained to the KeyboardInterrupt, not as the interrupt itself."""
    seen: set[int] = set()
    x: BaseException | None = exc
    while x is not None and id(x) not in seen:
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as an interrupt, so that it takes every path a
    Ctrl-C takes: worker processes stopped, finished images kept, the MLflow run KILLED."""


_TERMINATED = False


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    global _TERMINATED
    if _TERMINATED:
        return  # a second SIGTERM while stopping: let the first one finish the clean-up
    _TERMINATED = True
    raise Terminated(f"terminated (signal {signum})")


@contextmanager
def stop_on_sigterm() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in this process; the previous
    handler is restored after it. Only a SIGTERM that would kill the process (the default
    action) is taken over: outside the main thread (signal handlers can only be set there),
    when SIGTERM is ignored, or when a launcher has a handler of its own -- submitit's jobs
    log and bypass it, since Slurm sends SIGTERM ahead of a preemption it requeues after --
    the block runs as it would without it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous is not signal.SIG_DFL:
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def terminated(exc: BaseException | None = None) -> bool:
    """True when this process has received a SIGTERM (or ``exc``'s chain holds one). An error
    that surfaces after it -- a worker the same signal killed, say -- is part of the stop."""
    if _TERMINATED:
        return True
    seen: set[int] = set()
    x: BaseException | None = exc
    while x is not None and id(x) not in seen:
        if isinstance(x, Terminated):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False
