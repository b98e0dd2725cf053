"""``front=given`` (default): the dataset's ``front_quad``, else ``front=`` from the
command line (furniseg.predict), else the whole image."""

from __future__ import annotations

from furniseg.core.interfaces import FrontFinder
from furniseg.core.registry import FRONT
from furniseg.core.types import Found, Sample


@FRONT.register("given")
class GivenFront(FrontFinder):
    def __init__(self, long_side: int = 500) -> None:
        self.long_side = long_side

    def find(self, sample: Sample) -> Found:
        return Found([] if sample.front_quad is None else [sample.front_quad])
