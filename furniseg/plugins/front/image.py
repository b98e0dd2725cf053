"""``front=image``: the whole image is the front, on purpose (a quad given is not read)."""

from __future__ import annotations

from furniseg.core.interfaces import FrontFinder
from furniseg.core.registry import FRONT
from furniseg.core.types import Found, Sample


@FRONT.register("image")
class WholeImage(FrontFinder):
    def __init__(self, long_side: int = 500) -> None:
        self.long_side = long_side

    def find(self, sample: Sample) -> Found:
        return Found([])
