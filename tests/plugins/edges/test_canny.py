"""canny edges and the edge F-measure."""

from __future__ import annotations

import numpy as np
from edge_quality import edge_f1
from furniseg_toy.fronts import grid_layout, toy_front

from furniseg.core.registry import EDGES


def test_canny_finds_the_grid_and_low_contrast_too():
    boxes, labels = grid_layout(400, 300, [[1, 1], [1]])
    for contrast in (1.0, 0.25):
        front = toy_front(boxes, labels, 400, 300, contrast=contrast, with_depth=False)
        em = EDGES.build({"name": "canny"}).detect(front)
        assert em.binary.dtype == bool and em.binary.shape == (300, 400)
        assert em.binary[0].all() and em.binary[:, -1].all()  # front border added
        assert edge_f1(em.binary, boxes, (300, 400)) > 0.5


def test_canny_depth_layer_only_with_depth():
    boxes, labels = grid_layout(400, 300, [[1, 1], [1]])
    front = toy_front(boxes, labels, 400, 300)
    assert "depth" not in EDGES.build({"name": "canny"}).detect(front).layers
    em = EDGES.build({"name": "canny"}, use_depth=True).detect(front)
    assert "depth" in em.layers


def test_edge_f1_perfect_shifted_and_empty():
    boxes = np.array([[20, 20, 120, 80]], float)
    shape = (100, 150)
    perfect = np.zeros(shape, bool)
    perfect[20, 20:120] = perfect[79, 20:120] = True
    perfect[20:80, 20] = perfect[20:80, 119] = True
    assert edge_f1(perfect, boxes, shape) == 1.0
    assert edge_f1(np.roll(perfect, 2, axis=0), boxes, shape) > 0.9  # within tolerance
    assert edge_f1(np.roll(perfect, 6, axis=0), boxes, shape) < 0.6
    assert edge_f1(np.zeros(shape, bool), boxes, shape) == 0.0
