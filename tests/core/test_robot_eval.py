"""The robot-output metrics (handles/*, articulation/*, geometry/*): counted over correctly
found elements, absent (not zero) when the annotations do not record them; the generator's
3D corners and the 3D description of its true elements."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core import evaluation as ev
from furniseg.core.metric import Intrinsics, describe
from furniseg.core.types import MOTIONS
from furniseg.data.generator import generate_sample
from furniseg.data.params import GeneratorParams

DOOR_ATTRS = {
    "handles": np.array([[80.0, 40.0, 86.0, 70.0]]),
    "motion": "revolute",
    "hinge": "left",
}
DRAWER_ATTRS = {"handles": np.array([[140.0, 10.0, 170.0, 16.0]]), "motion": "prismatic"}


def _two_elements():
    gt_boxes = np.array([[0.0, 0.0, 100.0, 120.0], [110.0, 0.0, 200.0, 30.0]])
    gt_labels = np.array([0, 1])
    return gt_boxes, gt_labels, [dict(DOOR_ATTRS), dict(DRAWER_ATTRS)]


def test_robot_counts_score_handles_hinges_and_motions_over_found_elements():
    gt_boxes, gt_labels, attrs = _two_elements()
    pred_boxes = np.array([[111.0, 1.0, 199.0, 29.0], [1.0, 0.0, 99.0, 119.0], [0, 130, 50, 160]])
    pred_labels = np.array([1, 0, 2])
    handles = [
        np.array([[141.0, 10.0, 169.0, 16.0], [120.0, 20.0, 124.0, 24.0]]),  # one right, one extra
        np.array([[60.0, 40.0, 64.0, 44.0]]),  # the door's: wrong place, centre outside
        np.zeros((0, 4)),
    ]
    hinges = ["", "right", ""]
    pairs = ev.match(pred_boxes, gt_boxes)
    c = ev.robot_counts(pairs, pred_labels, handles, hinges, gt_labels, attrs)
    m = ev.metrics(c)
    assert (c.handle_pred, c.handle_gt, c.handle_tp, c.handle_centre_hits) == (3, 2, 1, 1)
    assert m["handles/precision"] == pytest.approx(1 / 3)
    assert m["handles/recall"] == pytest.approx(0.5)
    assert m["handles/f1"] == pytest.approx(0.4)
    assert m["handles/center_hit"] == pytest.approx(0.5)
    assert m["articulation/hinge_acc"] == 0.0  # said right, is left
    assert m["articulation/motion_acc"] == 1.0
    hinges[1] = "left"
    m = ev.metrics(ev.robot_counts(pairs, pred_labels, handles, hinges, gt_labels, attrs))
    assert m["articulation/hinge_acc"] == 1.0


def test_a_door_found_as_a_drawer_counts_for_motion_not_for_hinge():
    gt_boxes, gt_labels, attrs = _two_elements()
    pairs = ev.match(gt_boxes, gt_boxes)
    c = ev.robot_counts(pairs, np.array([1, 1]), [np.zeros((0, 4))] * 2, ["", ""], gt_labels, attrs)
    assert (c.hinge_n, c.motion_n, c.motion_ok) == (0, 2, 1)


def test_without_robot_annotations_the_metrics_are_absent_not_zero():
    gt_boxes, gt_labels, _ = _two_elements()
    pairs = ev.match(gt_boxes, gt_boxes)
    c = ev.evaluate_image(gt_boxes, gt_labels, gt_boxes, gt_labels)
    c += ev.robot_counts(pairs, gt_labels, [], [], gt_labels, [])
    m = ev.metrics(c)
    assert m["structure/f1"] == 1.0
    assert not [k for k in m if k.split("/")[0] in ("handles", "articulation", "geometry")]


@pytest.fixture(scope="module")
def sample():
    return generate_sample(GeneratorParams(seed=3, n=1), 0)


def test_generator_corners_project_onto_the_true_boxes(sample):
    k = Intrinsics.of(sample.meta, sample.width, sample.height)
    fronts = [i for i, lab in enumerate(sample.labels) if lab != 2]  # shelves are clipped
    assert fronts
    for i in fronts:
        c = sample.attrs[i]["corners"]
        uv = np.c_[k.fx * c[:, 0] / c[:, 2] + k.cx, k.fy * c[:, 1] / c[:, 2] + k.cy]
        box = [uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()]
        np.testing.assert_allclose(box, sample.boxes[i], atol=0.05)
        assert sample.attrs[i]["motion"] == MOTIONS[int(sample.labels[i])]


def test_true_boxes_described_in_3d_score_within_a_centimetre(sample):
    """The true boxes on the plane fitted to the (noisy) depth: the corner error is the
    plane's and the pixel grid's, and the axis of each door with its true hinge is right."""
    k = Intrinsics.of(sample.meta, sample.width, sample.height)
    img_quads = np.stack(
        [np.array([[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]]) for b in sample.boxes]
    )
    motions = [MOTIONS[int(lab)] for lab in sample.labels]
    hinges = [a.get("hinge", "") for a in sample.attrs]
    handles = [a["handles"] for a in sample.attrs]
    g = describe(img_quads, motions, hinges, handles, k, sample.depth, sample.front_quad)
    assert g.plane.metric
    pairs = (np.arange(len(sample.boxes)), np.arange(len(sample.boxes)))
    c = ev.robot_counts(pairs, sample.labels, handles, hinges, sample.labels, sample.attrs, g)
    m = ev.metrics(c)
    assert m["geometry/corner_err_mm"] < 10.0
    assert m["geometry/axis_err_deg"] < 2.0
    assert m["handles/f1"] == 1.0 and m["articulation/motion_acc"] == 1.0
    # a handle's grasp point lies in front of the plane or on it, within a few cm
    for centres in g.handle_centres:
        for p in centres:
            assert -0.01 < g.plane.normal @ p - g.plane.d < 0.06
