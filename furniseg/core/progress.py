"""Progress bars for long work: shown on a terminal, quiet in logs (per-item lines at debug)."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")
log = logging.getLogger("furniseg")


def progress(items: Iterable[T], total: int | None = None, desc: str = "") -> Iterator[T]:
    from tqdm import tqdm

    bar = tqdm(items, total=total, desc=desc, disable=not sys.stderr.isatty(), leave=False, file=sys.stderr)
    for i, item in enumerate(bar):
        log.debug("%s: item %d/%s", desc, i + 1, total if total is not None else "?")
        yield item
