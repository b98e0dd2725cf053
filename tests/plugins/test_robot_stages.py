"""The learned robot-output stages: ``handles=learned`` and ``articulation=learned``.

A few generated fronts, fitted on some and checked on the others (small models, so the
whole module stays well under a minute). The fronts all carry bar handles (``only="bar"``):
twenty training fronts of the full mix hold too few of each handle kind to learn from;
benchmarks/dev_robot_stages.py measures the full mix."""

from __future__ import annotations

import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from furniseg.core.geometry import box_iou, moved_boxes, rectify
from furniseg.core.registry import ARTICULATION, HANDLES
from furniseg.core.types import HINGES, Front
from furniseg.data.generator import generate_sample
from furniseg.data.params import GeneratorParams
from furniseg.plugins.articulation.learned import LearnedArticulation
from furniseg.plugins.handles.learned import LearnedHandles

CONF = Path(__file__).resolve().parents[2] / "furniseg" / "conf"
N_TRAIN, N_TEST = 20, 6
SMALL = {"max_iter": 120, "reg_iter": 60}  # quick models for the tests


@pytest.fixture(scope="module")
def fronts() -> list[Front]:
    params = GeneratorParams(seed=11, n=N_TRAIN + N_TEST, only="bar")
    return [rectify(generate_sample(params, i), 500, use_depth=True) for i in range(params.n)]


@pytest.fixture(scope="module")
def fitted(fronts: list[Front]) -> tuple[LearnedHandles, LearnedArticulation]:
    train = fronts[:N_TRAIN]
    handles = LearnedHandles(use_depth=True, **SMALL).fit(train)
    detected = [handles.detect(f, f.gt_boxes, f.gt_labels) for f in train]
    artic = LearnedArticulation(use_depth=True).fit_detected(train, detected)
    return handles, artic


def _recall_and_hits(handles: LearnedHandles, fronts: list[Front]) -> tuple[float, float]:
    """Share of true handles matched at IoU > 0.5 (one-to-one per element), and share whose
    box holds a predicted handle's centre."""
    n_true = tp = hits = 0
    for f in fronts:
        found = handles.detect(f, f.gt_boxes, f.gt_labels)
        for j, attrs in enumerate(f.gt_attrs):
            true = np.asarray(attrs["handles"]).reshape(-1, 4)
            pred = found[j]
            n_true += len(true)
            if len(true) == 0 or len(pred) == 0:
                continue
            iou = box_iou(pred, true)
            while iou.size and iou.max() > 0.5:
                i, k = np.unravel_index(int(iou.argmax()), iou.shape)
                tp += 1
                iou[i, :] = 0
                iou[:, k] = 0
            cx, cy = (pred[:, 0] + pred[:, 2]) / 2, (pred[:, 1] + pred[:, 3]) / 2
            inside = (
                (true[:, None, 0] <= cx)
                & (cx <= true[:, None, 2])
                & (true[:, None, 1] <= cy)
                & (cy <= true[:, None, 3])
            )
            hits += int(inside.any(axis=1).sum())
    assert n_true > 10, "the test fronts should carry handles"
    return tp / n_true, hits / n_true


def test_handles_found_on_held_out_fronts(fronts, fitted) -> None:
    handles, _ = fitted
    test = fronts[N_TRAIN:]
    recall, hits = _recall_and_hits(handles, test)
    assert recall >= 0.45, recall
    assert hits >= 0.65, hits
    for f in test:
        found = handles.detect(f, f.gt_boxes, f.gt_labels)
        assert len(found) == len(f.gt_boxes)
        for box, lab, hb in zip(f.gt_boxes, f.gt_labels, found, strict=True):
            assert hb.ndim == 2 and hb.shape[1] == 4
            if lab == 2:
                assert len(hb) == 0  # open shelves have no handles
            else:
                assert len(hb) <= (1 if lab == 0 else 2)
                if len(hb):  # inside their element
                    assert (hb[:, 0] >= box[0] - 1).all() and (hb[:, 2] <= box[2] + 1).all()


def test_hinges_on_held_out_doors(fronts, fitted) -> None:
    handles, artic = fitted
    correct = n = 0
    for f in fronts[N_TRAIN:]:
        found = handles.detect(f, f.gt_boxes, f.gt_labels)
        hinges = artic.infer(f, f.gt_boxes, f.gt_labels, found)
        assert len(hinges) == len(f.gt_boxes)
        for lab, attrs, hinge in zip(f.gt_labels, f.gt_attrs, hinges, strict=True):
            if lab != 0:
                assert hinge == ""
                continue
            assert hinge in HINGES
            if attrs.get("hinge"):
                n += 1
                correct += int(hinge == attrs["hinge"])
    assert n >= 4
    assert correct / n >= 0.75, (correct, n)


class _NoTouch:
    """A depth map that fails the test on any use at all."""

    def __getattr__(self, name: str):
        raise AssertionError(f"depth read ({name}) with depth off")

    def __array__(self, *args, **kwargs):
        raise AssertionError("depth read with depth off")

    def __getitem__(self, key):
        raise AssertionError("depth read with depth off")

    def __bool__(self) -> bool:
        raise AssertionError("depth read with depth off")


def test_depth_off_never_reads_depth(fronts) -> None:
    trapped = [replace(f, depth=_NoTouch()) for f in fronts[:4]]
    handles = LearnedHandles(use_depth=False, **SMALL).fit(trapped[:3])
    found = [handles.detect(f, f.gt_boxes, f.gt_labels) for f in trapped]
    artic = LearnedArticulation(use_depth=False).fit_detected(trapped[:3], found[:3])
    artic.infer(trapped[3], trapped[3].gt_boxes, trapped[3].gt_labels, found[3])
    # the trap itself works: with depth on the same front is read
    with pytest.raises(AssertionError, match="depth read"):
        LearnedHandles(use_depth=True)._maps(trapped[0], np.zeros((0, 4), dtype=int), [])


def test_fronts_without_handle_attrs(fronts) -> None:
    """Old datasets: no "handles" (nor "hinge") per box, or no attributes at all."""
    bare = [
        replace(f, gt_attrs=[{"motion": a.get("motion", "")} for a in f.gt_attrs])
        for f in fronts[:2]
    ] + [replace(f, gt_attrs=[]) for f in fronts[2:3]]
    handles = LearnedHandles(use_depth=True, **SMALL).fit(bare)
    for f in bare:
        found = handles.detect(f, f.gt_boxes, f.gt_labels)
        assert len(found) == len(f.gt_boxes)
        assert all(hb.shape == (0, 4) for hb in found)
    artic = LearnedArticulation().fit_detected(
        bare, [[np.zeros((0, 4))] * len(f.gt_boxes) for f in bare]
    )
    f = fronts[3]
    hinges = artic.infer(f, f.gt_boxes, f.gt_labels, [np.zeros((0, 4))] * len(f.gt_boxes))
    assert [h != "" for h in hinges] == [lab == 0 for lab in f.gt_labels]
    assert all(h in HINGES for h, lab in zip(hinges, f.gt_labels, strict=True) if lab == 0)


def test_state_round_trip(fronts, fitted) -> None:
    handles, artic = fitted
    f = fronts[-1]
    found = handles.detect(f, f.gt_boxes, f.gt_labels)
    hinges = artic.infer(f, f.gt_boxes, f.gt_labels, found)
    h2 = LearnedHandles(use_depth=True, **SMALL)
    h2.set_state(pickle.loads(pickle.dumps(handles.get_state())))
    a2 = LearnedArticulation(use_depth=True)
    a2.set_state(pickle.loads(pickle.dumps(artic.get_state())))
    found2 = h2.detect(f, f.gt_boxes, f.gt_labels)
    assert len(found2) == len(found)
    for a, b in zip(found, found2, strict=True):
        np.testing.assert_allclose(a, b)
    assert a2.infer(f, f.gt_boxes, f.gt_labels, found2) == hinges
    # an unfitted stage has nothing to say
    assert all(len(hb) == 0 for hb in LearnedHandles().detect(f, f.gt_boxes, f.gt_labels))


@pytest.mark.parametrize("kind", ["handles", "articulation"])
def test_config_builds(kind: str) -> None:
    cfg = OmegaConf.load(CONF / kind / "learned.yaml")
    registry = HANDLES if kind == "handles" else ARTICULATION
    plugin = registry.build(cfg, use_depth=False)
    assert plugin.use_depth is False
    assert type(plugin) is (LearnedHandles if kind == "handles" else LearnedArticulation)


def _moved(f: Front, seed: int, scale: float = 0.032) -> Front:
    """The front with its boxes' sides moved as far as the selection's boxes lie from the
    true ones (median about 2 % of the box's size); the true handles stay."""
    move = np.clip(np.random.default_rng(seed).laplace(0.0, scale, f.gt_boxes.shape), -0.2, 0.2)
    return replace(f, gt_boxes=moved_boxes(f.gt_boxes, move))


def test_views_with_moved_boxes_are_learned_from(fronts) -> None:
    """``jitter_views``: each training front is seen again with its boxes moved, and those
    views' candidates are learned from too (about twice the rows of the plain fit)."""
    train = fronts[:N_TRAIN]
    plain = LearnedHandles(use_depth=True, jitter_views=0, **SMALL).fit(train)
    twice = LearnedHandles(use_depth=True, jitter_views=1, **SMALL).fit(train)
    assert 1.6 * plain.n_train_ < twice.n_train_ < 2.4 * plain.n_train_
    moved = [_moved(f, k) for k, f in enumerate(fronts[N_TRAIN:])]
    recall, hits = _recall_and_hits(twice, moved)
    assert recall >= 0.4 and hits >= 0.6, (recall, hits)
