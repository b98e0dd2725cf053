"""The run's pictures: quiet matplotlib, the proposals picture and the overlays' marks."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from furniseg.app import visualize as vis

ROOT = Path(__file__).resolve().parents[2]


def test_first_picture_prints_no_font_cache_line(tmp_path):
    """A first run (empty matplotlib cache, so the font cache really is built) under a root
    logger at INFO, as Hydra sets it: no font-cache line, other matplotlib warnings kept."""
    script = textwrap.dedent(
        """
        import logging, sys
        import numpy as np
        logging.basicConfig(level=logging.INFO, stream=sys.stderr)
        from furniseg.app import visualize as vis
        vis.confusion_png(sys.argv[1], np.eye(3, dtype=int), "t")
        fm = logging.getLogger("matplotlib.font_manager")
        fm.warning("Matplotlib is building the font cache; this may take a moment.")
        fm.warning("findfont: Font family 'NoSuchFont' not found.")
        """
    )
    cache = tmp_path / "mplconfig"
    cache.mkdir()
    env = dict(os.environ, MPLCONFIGDIR=str(cache), PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "c.png")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert any(cache.iterdir())  # the cache was built by this process
    said = done.stdout + done.stderr
    assert "font cache" not in said and "fontManager" not in said, said
    assert "NoSuchFont" in said  # a real warning still comes through
    assert (tmp_path / "c.png").stat().st_size > 0


def _reddish(region: np.ndarray) -> int:
    """Pixels of the marking colour (vis.WRONG) in an RGB region."""
    r, g, b = (region[..., i].astype(int) for i in range(3))
    wr, wg, wb = vis.WRONG
    return int(((abs(r - wr) < 40) & (abs(g - wg) < 40) & (abs(b - wb) < 40)).sum())


def _quads(boxes: np.ndarray) -> np.ndarray:
    return np.stack([boxes[:, [0, 1]], boxes[:, [2, 1]], boxes[:, [2, 3]], boxes[:, [0, 3]]], 1)


def test_overlay_scores_the_image_and_marks_the_miss_and_the_false_positive():
    """Truth A (door) and B (drawer); predicted A (found) and C (matches nothing): B is
    missed, C a false positive; precision = recall = F1 = 1/2."""
    rgb = np.full((120, 160, 3), 128, np.uint8)
    a, b, c = [10, 10, 60, 110], [70, 10, 150, 50], [70, 70, 150, 110]
    gt, gt_labels = np.array([a, b], float), np.array([0, 1])
    pred, pred_labels = np.array([a, c], float), np.array([0, 2])
    score = vis.image_score(pred, pred_labels, gt, gt_labels)
    assert score.missed.tolist() == [1] and score.false_pos.tolist() == [1]
    assert score.metrics["structure/f1"] == 0.5 and score.labels_right == 1
    assert score.text.startswith("precision 50%  recall 50%  F1 50%  (IoU > 0.65)")

    pic = vis.overlay(rgb, gt, gt_labels, _quads(pred), pred_labels, pred)
    top = 2 * vis.STRIP  # the score strip, then the panels' titles
    assert pic.shape[1] == 3 * 160 + 2 * 6
    assert (pic[: vis.STRIP] < 100).any()  # the score is written in its strip

    def panel(k: int, box) -> np.ndarray:  # the inside of a box in panel k
        x0, y0, x1, y1 = (int(v) for v in box)
        x = k * (160 + 6)
        return pic[top + y0 + 2 : top + y1 - 2, x + x0 + 2 : x + x1 - 2]

    assert _reddish(panel(1, b)) > 50  # the miss, outlined in the ground truth
    assert _reddish(panel(1, a)) == 0  # the found element is not
    assert _reddish(panel(2, c)) > 50  # the false positive, crossed out
    assert _reddish(panel(2, a)) == 0
    assert _reddish(panel(0, [0, 0, 160, 120])) == 0  # the input is left alone
    # the legend names the marks: more entries than the labels' legend, so not it
    foot = pic[top + 120 :]
    assert _reddish(foot) > 0 and not np.array_equal(foot, vis.legend(pic.shape[1]))


def test_overlay_of_a_perfect_prediction_has_no_marks():
    rgb = np.full((120, 160, 3), 128, np.uint8)
    gt = np.array([[10, 10, 60, 110], [70, 10, 150, 50]], float)
    pic = vis.overlay(rgb, gt, np.array([0, 1]), _quads(gt), np.array([0, 1]))
    assert _reddish(pic[2 * vis.STRIP : 2 * vis.STRIP + 120]) == 0
    assert vis.image_score(gt, [0, 1], gt, [0, 1]).text.startswith("precision 100%")


def test_proposals_picture_shows_scores_truth_and_its_own_legend():
    front = np.full((100, 200, 3), 150, np.uint8)
    edges = np.zeros((100, 200), np.float32)
    truth = np.array([[10, 10, 90, 90], [110, 10, 190, 90]], float)
    rng = np.random.default_rng(0)
    junk = np.column_stack([rng.uniform(0, 80, (500, 2)), rng.uniform(100, 200, (500, 2))])
    junk[:, [1, 3]] = np.clip(junk[:, [1, 3]], 0, 99)
    boxes = np.vstack([truth[:1] + 1, junk])  # the first truth is found, the second is not
    scores = np.concatenate([[1.0], rng.uniform(0, 0.5, len(junk))])
    pic = vis.pool_picture(front, edges, boxes, scores, truth, max_boxes=100)
    h = vis.STRIP + 100
    pool = pic[vis.STRIP : h, 206:]
    is_truth = np.all(np.abs(pool.astype(int) - vis.TRUTH) < 30, axis=2)
    # the found truth: a solid outline; the one no proposal matches: dashed, with gaps
    top_found, top_missed = is_truth[12:15, 14:86].any(axis=0), is_truth[12:15, 114:186].any(axis=0)
    assert top_found.all() and 0.3 < top_missed.mean() < 0.8
    # semi-transparent outlines: no proposal line is drawn in a pure ramp colour at full
    # strength over the grey, so the front shows through (pixels differ from the ramp)
    ramp = vis._ramp(256)
    opaque = np.all(np.abs(pool[..., None, :].astype(float) - ramp) < 3, axis=3).any(axis=2)
    assert opaque.mean() < 0.01
    # its legend is its own (the score ramp and the truth marks), not the labels'
    foot = pic[h:]
    assert not np.array_equal(foot, vis.legend(pic.shape[1])[: len(foot)])
    assert not any(np.all(foot == c, axis=2).sum() > 50 for c in vis.COLORS)
    assert np.all(np.abs(foot.astype(int) - vis.TRUTH) < 30, axis=2).any()


def test_side_by_side_footer_is_optional():
    panels = [np.zeros((10, 200, 3), np.uint8)] * 2
    assert vis.side_by_side(panels, ["a", "b"], footer=None).shape[0] == 10 + vis.STRIP
    assert vis.side_by_side(panels, ["a", "b"]).shape[0] == 10 + 2 * vis.STRIP
