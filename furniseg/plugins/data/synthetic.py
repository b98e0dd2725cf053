"""``data=synthetic``: the built-in generated RGB-D set, cached under runs/datasets/."""

from __future__ import annotations

from dataclasses import asdict

from furniseg.core.interfaces import Dataset
from furniseg.core.registry import DATA
from furniseg.core.types import Sample
from furniseg.data.cache import cached_set
from furniseg.data.coco import load_dataset
from furniseg.data.params import GeneratorParams


@DATA.register("synthetic")
class SyntheticDataset(Dataset):
    """Generated on first use into ``<cwd>/runs/datasets/synthetic-<key>/`` (key = hash of
    every generator parameter and the generator version), then read back by the same
    loader as ``data=coco``, so both give identical samples."""

    def __init__(
        self,
        n: int = 160,
        seed: int = 0,
        cache_dir: str | None = None,
        width: int = 640,
        height: int = 480,
        focal: float = 525.0,
        distance_min: float = 0.8,
        distance_max: float = 3.5,
        p_jpeg: float = 0.3,
        noise: float = 1.0,
        p_objects: float = 0.5,
        depth_noise: bool = True,
        supersample: int = 1,
        styles: str = "real",
        leave_out: str = "",
        only: str = "",
        angled: float = 0.0,
        yaw_max: float = 35.0,
        pitch_max: float = 35.0,
        height_min: float = 0.5,
        height_max: float = 1.8,
    ) -> None:
        self.n = n
        self.seed = seed
        self.cache_dir = cache_dir
        self.width = width
        self.height = height
        self.focal = focal
        self.distance_min = distance_min
        self.distance_max = distance_max
        self.p_jpeg = p_jpeg
        self.noise = noise
        self.p_objects = p_objects
        self.depth_noise = depth_noise
        self.supersample = supersample
        self.styles = styles
        self.leave_out = leave_out
        self.only = only
        self.angled = angled
        self.yaw_max = yaw_max
        self.pitch_max = pitch_max
        self.height_min = height_min
        self.height_max = height_max

    def params(self) -> GeneratorParams:
        keys = set(asdict(GeneratorParams()))
        return GeneratorParams(**{k: v for k, v in vars(self).items() if k in keys})

    def check(self) -> None:
        self.params()  # GeneratorParams checks every value

    def load(self) -> list[Sample]:
        return load_dataset(cached_set(self.params(), self.cache_dir))
