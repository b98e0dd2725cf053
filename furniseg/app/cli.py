"""Shared command-line behaviour: exit codes and one-line errors (docs/reference.md).

0 success; 2 bad input or bad config (one line on stderr, no traceback unless
HYDRA_FULL_ERROR=1); 1 an internal error; 130 interrupted by Ctrl-C (SIGINT), 143 by SIGTERM
(128 + the signal number, as a shell reports a process the signal killed).
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable
from typing import Any, NoReturn

from furniseg.app.parallel import worker_death
from furniseg.app.signals import (
    in_sweep_worker,
    interrupt_in,
    stop_on_sigterm,
    stop_once_on_sigint,
    terminated,
    wait_for_fellow_workers,
)
from furniseg.core.errors import FurnisegError


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    if os.environ.get("HYDRA_FULL_ERROR") == "1" and sys.exc_info()[0] is not None:
        traceback.print_exc()
    sys.exit(code)


def interrupted(exc: BaseException) -> NoReturn:
    """Exit as an interrupt: 143 after a SIGTERM, else 130. In a sweep's worker process
    (joblib), the job's clean-up done, the process itself exits: a ``SystemExit`` would only
    end the job, and the worker would go on to the launcher's next one. It exits once the
    other workers have ended their jobs too (:func:`wait_for_fellow_workers`)."""
    code = 143 if terminated(exc) else 130
    print("terminated" if code == 143 else "interrupted", file=sys.stderr)
    if in_sweep_worker():
        sys.stdout.flush()
        sys.stderr.flush()
        wait_for_fellow_workers()  # its exit would have the pool kill them mid-clean-up
        os._exit(code)
    sys.exit(code)


def guarded(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Run fn, mapping user errors to exit 2, a worker process that died to exit 1 with one
    line naming it, and interrupts to 130 (Ctrl-C) or 143 (SIGTERM, which from here on stops
    the run as a Ctrl-C does)."""
    try:
        with stop_on_sigterm(), stop_once_on_sigint():  # the latter in a sweep worker only
            return fn(*args, **kwargs)
    except FurnisegError as exc:
        fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 2)
    except Exception as exc:
        # Ctrl-C inside compiled code arrives as a SystemError; after a SIGTERM, an error
        # such as a worker the same signal killed is part of the stop
        if interrupt_in(exc) or terminated(exc):
            interrupted(exc)
        died = worker_death(exc)
        if died is None:
            raise
        fail(died, 1)
    except KeyboardInterrupt as exc:
        interrupted(exc)


def parse_kv(argv: list[str], allowed: dict[str, Any], prog: str) -> dict[str, Any]:
    """``key=value`` arguments for the small commands (datagen, predict, compare)."""
    out = dict(allowed)
    for arg in argv:
        if arg in ("-h", "--help"):
            print(
                f"usage: python -m {prog} "
                + " ".join(f"{k}={'VALUE' if v is None else v}" for k, v in allowed.items())
            )
            sys.exit(0)
        if "=" not in arg:
            fail(f"{prog}: expected key=value, got {arg!r}; keys: {', '.join(allowed)}")
        k, v = arg.split("=", 1)
        if k not in allowed:
            fail(f"{prog}: unknown key {k!r}; keys: {', '.join(allowed)}")
        out[k] = v
    return out
