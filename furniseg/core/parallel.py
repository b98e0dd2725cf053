"""An ordered map over worker processes that each hold one large object (a fitted
pipeline) for the whole map, instead of receiving it with every task.

Workers are *spawned* (a fresh interpreter: the parent's threads and compiled state are not
forked) and ignore Ctrl-C, which the parent turns into stopping the map: jobs not yet
started are dropped and the ones in hand finish before the parent goes on (images: a second
at most), or, for long jobs (``finish_in_hand=False``: whole folds), the workers are
terminated at once -- also when a job fails, so that the error surfaces without waiting.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

from joblib import effective_n_jobs

_HELD: Any = None


def _hold(obj: Any) -> None:
    global _HELD
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _HELD = obj


def _call(job: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    fn, args = job
    return fn(_HELD, *args)


def ordered_map(
    fn: Callable[..., Any],
    held: Any,
    jobs: Sequence[tuple[Any, ...]],
    n_jobs: int,
    finish_in_hand: bool = True,
) -> Iterator[Any]:
    """``fn(held, *job)`` for every job, in order, each as soon as it and those before it
    are done: in this process for ``n_jobs`` 1 (or fewer than two jobs), else in
    ``n_jobs`` worker processes (-1: all cores) that receive ``held`` once. ``fn`` must be
    a module-level function."""
    n = min(effective_n_jobs(n_jobs), len(jobs))
    if n <= 1:
        yield from (fn(held, *job) for job in jobs)
        return
    pool = ProcessPoolExecutor(
        max_workers=n, mp_context=get_context("spawn"), initializer=_hold, initargs=(held,)
    )
    try:
        yield from pool.map(_call, [(fn, tuple(job)) for job in jobs])
    except BaseException:
        if not finish_in_hand:
            # the executor has no public way to stop running jobs
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                proc.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
