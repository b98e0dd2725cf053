import numpy as np
import pytest

from furniseg.core import evaluation as ev


def _boxes(*b):
    return np.array(b, dtype=float).reshape(-1, 4)


GT = _boxes([0, 0, 100, 100], [100, 0, 200, 100], [0, 100, 200, 150])
GL = np.array([0, 1, 2])


def test_perfect_prediction_scores_one_everywhere():
    m = ev.metrics(ev.evaluate_image(GT, GL, GT, GL))
    for k in (
        "structure/precision",
        "structure/recall",
        "structure/f1",
        "label/acc_door",
        "label/acc_drawer",
        "label/acc_shelf",
        "segmentation/combined",
    ):
        assert m[k] == pytest.approx(1.0), k


def test_shifted_box_just_below_and_just_above_threshold():
    # a 100x100 box shifted by d along x has IoU (100-d)/(100+d); 0.65 at d = 21.21
    above = ev.evaluate_image(_boxes([21, 0, 121, 100]), [0], GT[:1], GL[:1])
    below = ev.evaluate_image(_boxes([21.5, 0, 121.5, 100]), [0], GT[:1], GL[:1])
    assert above.tp == 1 and below.tp == 0
    assert ev.metrics(below)["structure/f1"] == 0.0


def test_swapped_labels_keep_structure_and_lose_label_accuracy():
    m = ev.metrics(ev.evaluate_image(GT, np.array([1, 0, 2]), GT, GL))
    assert m["structure/f1"] == 1.0
    assert (
        m["label/acc_door"] == 0.0 and m["label/acc_drawer"] == 0.0 and m["label/acc_shelf"] == 1.0
    )
    assert m["segmentation/combined"] == pytest.approx(1 / 3)
    c = ev.evaluate_image(GT, np.array([1, 0, 2]), GT, GL)
    assert c.confusion[0, 1] == 1 and c.confusion[1, 0] == 1 and c.confusion[2, 2] == 1


def test_empty_predictions():
    m = ev.metrics(ev.evaluate_image(np.zeros((0, 4)), np.zeros(0, int), GT, GL))
    assert (
        m["structure/recall"] == 0.0
        and m["structure/precision"] == 0.0
        and m["structure/f1"] == 0.0
    )
    # every class is there and none was found: each scores 0 (not left out of the mean)
    assert m["label/acc_door"] == 0.0 and m["label/acc_mean"] == 0.0
    assert m["segmentation/combined"] == 0.0


def test_a_class_never_found_counts_in_the_mean_and_one_absent_does_not():
    # door and drawer found with the right labels, the shelf missed: mean of 1, 1, 0
    m = ev.metrics(ev.evaluate_image(GT[:2], GL[:2], GT, GL))
    assert m["label/acc_shelf"] == 0.0
    assert m["label/acc_mean"] == pytest.approx(2 / 3)
    assert m["segmentation/combined"] == pytest.approx(2 / 3 * 2 / 3)
    # no shelf in the ground truth at all: it has no accuracy and the mean is of two
    m = ev.metrics(ev.evaluate_image(GT[:2], GL[:2], GT[:2], GL[:2]))
    assert "label/acc_shelf" not in m and m["label/acc_mean"] == 1.0
    # summed over images, and through the JSON records predict writes
    from furniseg.predict.outputs import counts_from_json, counts_to_json

    c = ev.evaluate_image(GT[:2], GL[:2], GT, GL)
    c += ev.evaluate_image(GT, GL, GT, GL)
    assert list(c.gt_per_class) == [2, 2, 2]
    assert ev.metrics(counts_from_json(counts_to_json(c))) == ev.metrics(c)


def test_empty_ground_truth():
    m = ev.metrics(ev.evaluate_image(GT, GL, np.zeros((0, 4)), np.zeros(0, int)))
    assert m["structure/precision"] == 0.0
    both_empty = ev.metrics(ev.evaluate_image(np.zeros((0, 4)), [], np.zeros((0, 4)), []))
    assert both_empty["structure/precision"] == 1.0 and both_empty["structure/recall"] == 1.0


def test_matching_is_one_to_one_and_optimal_not_greedy():
    gt = _boxes([0, 0, 100, 100], [10, 0, 110, 100])  # two overlapping truths
    pred = _boxes([5, 0, 105, 100], [0, 0, 100, 100])
    # greedy on the best IoU would give pred0->gt0 or gt1 first; optimal matches both
    pi, gi = ev.match(pred, gt, 0.65)
    assert len(pi) == 2 and len(set(pi)) == 2 and len(set(gi)) == 2
    dup = ev.evaluate_image(_boxes([0, 0, 100, 100], [0, 0, 100, 100]), [0, 0], GT[:1], GL[:1])
    assert dup.tp == 1 and ev.metrics(dup)["structure/precision"] == 0.5


def test_proposal_hits_and_counts_add_up():
    pool = np.vstack([GT[:2], _boxes([0, 100, 120, 150])])  # IoU 0.6 with the shelf
    assert ev.proposal_hits(pool, GT) == 2
    assert ev.proposal_hit_mask(pool, GT).tolist() == [True, True, False]  # which ones
    assert ev.proposal_hit_mask(pool[:0], GT).tolist() == [False] * 3
    c = ev.Counts(n_gt=3, prop_hits=2, prop_initial_hits=1, pool_sizes=[3])
    m = ev.metrics(c)
    assert m["proposals/recall"] == pytest.approx(2 / 3) and m[
        "proposals/recall_initial"
    ] == pytest.approx(1 / 3)
    total = ev.total([ev.evaluate_image(GT, GL, GT, GL), ev.evaluate_image(GT[:1], GL[:1], GT, GL)])
    assert total.tp == 4 and total.n_gt == 6 and total.n_pred == 4


def test_edge_f1_perfect_and_empty():
    gt = _boxes([10, 10, 60, 40])
    binary = ev.border_mask(gt, (50, 80))
    assert ev.edge_f1(binary, gt) == pytest.approx(1.0)
    assert ev.edge_f1(np.zeros((50, 80), bool), gt) == 0.0
    shifted = np.roll(binary, 2, axis=1)
    assert ev.edge_f1(shifted, gt, tol=2) > 0.95 and ev.edge_f1(shifted, gt, tol=0) < 0.7
