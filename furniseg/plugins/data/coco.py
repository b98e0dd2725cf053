"""``data=coco data.root=DIR``: any folder in the dataset layout (docs/reference.md)."""

from __future__ import annotations

from furniseg.core.errors import ConfigError
from furniseg.core.interfaces import Dataset
from furniseg.core.registry import DATA
from furniseg.core.types import Sample
from furniseg.data.coco import load_dataset


@DATA.register("coco")
class CocoDataset(Dataset):
    """A folder with annotations.json, rgb/ and optional depth/ (validated on load)."""

    def __init__(self, root: str | None = None) -> None:
        self.root = root

    def load(self) -> list[Sample]:
        if not self.root:
            raise ConfigError(
                "root: required for the coco dataset (e.g. data.root=DIR or test_data.root=DIR)"
            )
        return load_dataset(self.root)
