"""``n_jobs`` parallelises training too (the edge forest's trees, the objectness's training
pools and its two first-stage halves) and changes nothing: the same fitted models, the same
weighted pools."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from furniseg.app.config import compose
from furniseg.core.pipeline import Pipeline
from furniseg.core.registry import DATA


@pytest.mark.slow
def test_training_with_two_jobs_gives_the_same_models(small_dataset: Path) -> None:
    overrides = ["+energy=full", "depth=on", "data=coco", f"data.root={small_dataset}"]
    # small ensembles: the test is about sameness, not accuracy
    small = ["edges.n_estimators=4", "objectness.iterations=20", "objectness.fit_images=5"]
    samples = DATA.build(compose(overrides)["data"]).load()
    train, test = samples[:6], samples[6:]
    pipes = {}
    for n in (1, 2):
        pipe = Pipeline(compose([*overrides, *small, f"n_jobs={n}"]))
        assert pipe.plugins["edges"].n_jobs == n and pipe.plugins["objectness"].n_jobs == n
        pipes[n] = pipe.fit(train)
    # the pool boxes of the training fronts, serial and in two worker processes
    fronts = [pipes[2].front(s) for s in train]
    serial = [pipes[2].proposals(f)[1] for f in fronts]
    parallel = pipes[2].proposal_boxes(fronts)
    assert len(parallel) == len(fronts)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a, b)
    # the models fitted with one and with two jobs agree on unseen fronts; the forest is
    # left with one thread for detect()
    assert all(f.n_jobs == 1 for f in pipes[2].plugins["edges"].forests_.values())
    for s in test:
        f1, f2 = pipes[1].front(s), pipes[2].front(s)
        e1, b1 = pipes[1].proposals(f1)
        e2, b2 = pipes[2].proposals(f2)
        np.testing.assert_array_equal(e1.strength, e2.strength)
        np.testing.assert_array_equal(b1, b2)
        w1, w2 = pipes[1].weigh(f1, e1, b1), pipes[2].weigh(f2, e2, b2)
        assert w1.objectness is not None and np.ptp(w1.objectness) > 0
        np.testing.assert_array_equal(w1.objectness, w2.objectness)
        np.testing.assert_array_equal(w1.probs, w2.probs)
