from __future__ import annotations

import numpy as np

from furniseg.core.registry import AUGMENT
from furniseg.core.types import ProposalPool


def test_none_returns_pool_unchanged():
    pool = ProposalPool(boxes=np.array([[0, 0, 10, 10.0]]), n_initial=1, origin=np.array(["front"]))
    assert AUGMENT.build({"name": "none"}).augment(None, None, pool) is pool
