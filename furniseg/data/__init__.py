"""Datasets: the synthetic RGB-D furniture generator and the COCO-style dataset layout."""

from furniseg.data.cache import cached_set, generate_to
from furniseg.data.coco import load_dataset, write_dataset
from furniseg.data.generator import generate, generate_sample
from furniseg.data.params import GENERATOR_VERSION, GeneratorParams

__all__ = [
    "GENERATOR_VERSION",
    "GeneratorParams",
    "cached_set",
    "generate",
    "generate_sample",
    "generate_to",
    "load_dataset",
    "write_dataset",
]
