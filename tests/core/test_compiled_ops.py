"""The compiled operations against the library calls they replace: ``threshold_components``
against OpenCV's labelling, ``inlier_counts`` against the distance matrix."""

from __future__ import annotations

import cv2
import numpy as np

from furniseg.ops.depth import inlier_counts
from furniseg.ops.images import threshold_components


def _expected(mask: np.ndarray, min_area: int) -> list[tuple]:
    """(first pixel's raster index, left, top, right, bottom, area) per component of
    ``mask`` by OpenCV, in the raster order of their first pixels."""
    _, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    out = []
    for k in range(1, len(stats)):
        left, top, w, h, area = (int(v) for v in stats[k])
        if area >= min_area:
            first = int(np.flatnonzero(lab.ravel() == k)[0])
            out.append((first, left, top, left + w, top + h, area))
    return sorted(out)


def test_components_match_opencv_at_every_fraction() -> None:
    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur(rng.random((90, 160)).astype(np.float32), (0, 0), 1.5)
    img[30:33, 20:120] = 2.0  # a bar across two regions of different peaks
    top = np.full(img.shape, np.inf, np.float32)  # inf: never above the cut
    top[:50, :70] = img[:50, :70].max()
    top[20:, 60:] = 0.8  # overlapping the first region: its own peak wins there
    fracs = np.array([0.2, 0.35, 0.7])
    floor = 0.5
    rows = threshold_components(img, top, floor, fracs, 3)
    seen = 0
    for t, frac in enumerate(fracs):
        got = rows[rows[:, 0] == t]
        got = got[np.argsort(got[:, 6])]
        want = _expected(img >= np.maximum(np.float32(frac) * top, np.float32(floor)), 3)
        assert [tuple(int(v) for v in g[1:6]) for g in got] == [w[1:] for w in want]
        seen += len(want)
    assert seen > 20 and len(rows) == seen


def test_nothing_passes_below_the_floor_or_where_the_peak_is_unset() -> None:
    img = np.full((20, 20), 0.1, np.float32)
    img[5:8, 5:15] = 0.3
    top = np.full(img.shape, 0.3, np.float32)
    assert threshold_components(img, top, 0.5, np.array([0.2]), 1).shape == (0, 7)
    rows = threshold_components(img, top, 0.2, np.array([0.5]), 1)
    assert rows[:, 1:6].tolist() == [[5, 5, 15, 8, 30]]
    top[:] = np.inf
    assert threshold_components(img, top, 0.0, np.array([0.5]), 1).shape == (0, 7)


def test_inlier_counts_are_the_distance_matrix_vote() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(500, 3))
    band = rng.uniform(0.05, 0.5, 500)
    nrm = rng.normal(size=(40, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    off = rng.normal(size=40)
    want = (np.abs(pts @ nrm.T - off[None, :]) < band[:, None]).sum(axis=0)
    assert inlier_counts(pts, nrm, off, band).tolist() == want.tolist()
    # a plane through most of the points wins the vote
    flat = np.c_[rng.uniform(-1, 1, (500, 2)), np.full(500, 2.0)]
    flat[:100, 2] += rng.uniform(0.2, 1.0, 100)
    cands = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    got = inlier_counts(flat, cands, np.array([2.0, 0.0]), np.full(500, 0.01))
    assert got[0] == 400 and got[1] < 50


def test_percentile_is_numpys_to_the_bit():
    from furniseg.ops.images import percentile

    rng = np.random.default_rng(2)
    for t in range(400):
        a = np.abs(rng.normal(size=(int(rng.integers(1, 120)), int(rng.integers(1, 120)))))
        a = a.astype(np.float32 if t % 2 else np.float64)
        if t % 3 == 0:
            a[a < 1] = 0  # ties
        for q in (0, 90, 95, 99, 99.5, 100):
            assert percentile(a, q) == float(np.percentile(a, q)), (t, q)
