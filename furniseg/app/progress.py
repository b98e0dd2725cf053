"""Progress bars for long work: shown on a terminal, quiet in logs (per-item lines at debug).

A bar is drawn only when stderr is a terminal, so batch logs (SLURM, CI, joblib workers)
stay clean; the per-item lines go to the ``furniseg`` logger at DEBUG (with Hydra:
``hydra.verbose=furniseg``).
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")
log = logging.getLogger("furniseg")


def progress(
    items: Iterable[T],
    total: int | None = None,
    desc: str = "",
    name: Callable[[T], str] | None = None,
) -> Iterator[T]:
    """Yield ``items``; ``name(item)`` (optional) says which item a debug line is about."""
    from tqdm import tqdm

    bar = tqdm(
        items, total=total, desc=desc, disable=not sys.stderr.isatty(), leave=False, file=sys.stderr
    )
    t0 = time.perf_counter()
    for i, item in enumerate(bar):
        what = f" ({name(item)})" if name is not None else ""
        log.debug(
            "%s: item %d/%s%s after %.2f s",
            desc,
            i + 1,
            total if total is not None else "?",
            what,
            time.perf_counter() - t0,
        )
        yield item
