"""The line quads' scorer shipped with furniseg, for a model trained with the front given.

``front=auto`` learns its scorer on the training fronts when the model is trained with it
(``python -m furniseg front=auto``). A model trained with ``front=given`` (the main job)
has not, and ``furniseg.predict ... front=auto`` then uses this one: fitted on 300 images of
the generator's default mix, half of them at an angle (seed 2026, no benchmark's seed), with
depth and without. Rebuild it with::

    python -m furniseg.plugins.front.pretrained
"""

from __future__ import annotations

from functools import lru_cache
from importlib.resources import files
from pathlib import Path

import numpy as np

N_IMAGES, SEED, ANGLED = 300, 2026, 0.5


def _path(depth: bool) -> Path:
    return Path(str(files("furniseg") / "plugins" / "front" / "scorers")) / (
        "scorer_rgbd.npz" if depth else "scorer_rgb.npz"
    )


@lru_cache(maxsize=2)
def load(depth: bool) -> dict[str, np.ndarray] | None:
    """The shipped scorer (flattened trees) for colour with depth or without; None when the
    file is missing."""
    path = _path(depth)
    if not path.is_file():
        return None
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def main() -> None:
    from furniseg.data.generator import generate_sample
    from furniseg.data.params import GeneratorParams
    from furniseg.plugins.front.auto import AutoFront

    params = GeneratorParams(n=N_IMAGES, seed=SEED, angled=ANGLED)
    samples = [generate_sample(params, i) for i in range(N_IMAGES)]
    for depth in (False, True):
        finder = AutoFront(use_depth=depth).fit_samples(samples)
        assert finder.scorer_ is not None
        path = _path(depth)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **finder.scorer_)
        print(f"{path}: {path.stat().st_size / 1024:.0f} kB")


if __name__ == "__main__":
    main()
