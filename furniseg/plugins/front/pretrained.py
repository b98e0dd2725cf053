"""Building the line quads' scorers shipped with furniseg (:mod:`.shipped` loads them).

``front=auto`` learns its scorer on the training fronts when the model is trained with it
(``python -m furniseg front=auto``). A model trained with ``front=given`` (the main job)
has not, and ``furniseg.predict ... front=auto`` then uses the shipped one: fitted on 300
images of the generator's default mix, half of them at an angle (seed 2026, no benchmark's
seed), with depth and without. Rebuild it with::

    python -m furniseg.plugins.front.pretrained
"""

from __future__ import annotations

import numpy as np

N_IMAGES, SEED, ANGLED = 300, 2026, 0.5


def main() -> None:
    from furniseg.data.generator import generate_sample
    from furniseg.data.params import GeneratorParams
    from furniseg.plugins.front import shipped
    from furniseg.plugins.front.auto import AutoFront

    params = GeneratorParams(n=N_IMAGES, seed=SEED, angled=ANGLED)
    samples = [generate_sample(params, i) for i in range(N_IMAGES)]
    for depth in (False, True):
        finder = AutoFront(use_depth=depth).fit_samples(samples)
        assert finder.scorer_ is not None
        out = shipped.path(depth)
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out, **finder.scorer_)
        print(f"{out}: {out.stat().st_size / 1024:.0f} kB")


if __name__ == "__main__":
    main()
