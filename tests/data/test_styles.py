"""The generator's construction styles (furniseg/data/styles.py): every style renders and
obeys the annotation rule, the same seed gives the same images, and the style-transfer
protocol's sets hold or lack the style they should."""

from __future__ import annotations

import numpy as np
import pytest

from furniseg.core.errors import ConfigError, InputError
from furniseg.core.geometry import box_iou
from furniseg.data.coco import load_dataset, write_dataset
from furniseg.data.generator import generate, generate_sample
from furniseg.data.params import GeneratorParams
from furniseg.data.styles import CHOICES, FAMILIES, resolve

SMALL = {"width": 320, "height": 240, "focal": 262.5}


def _check_rule(s) -> None:
    """One box per element, each inside the image; no element inside another (a panel,
    frame or moulding never gets a box); each handle inside its element."""
    h, w = s.rgb.shape[:2]
    assert len(s.boxes) and len(s.attrs) == len(s.boxes)
    assert (s.boxes[:, :2] >= -1).all() and (s.boxes[:, 2] <= w + 1).all()
    assert (s.boxes[:, 3] <= h + 1).all()
    iou = box_iou(s.boxes, s.boxes) - np.eye(len(s.boxes))
    assert iou.max() < 0.1
    for box, a, lab in zip(s.boxes, s.attrs, s.labels, strict=True):
        assert a["motion"] == ("revolute", "prismatic", "none")[lab]
        assert (lab == 0) == ("hinge" in a)
        for hb in a["handles"]:
            assert box[0] - 2 <= hb[0] < hb[2] <= box[2] + 2
            assert box[1] - 2 <= hb[1] < hb[3] <= box[3] + 2


@pytest.mark.parametrize("only", [c for c in CHOICES if c != "none"])
def test_every_style_renders_and_obeys_the_annotation_rule(only):
    params = GeneratorParams(n=3, seed=1, styles="real", only=only, **SMALL)
    for s in generate(params):
        _check_rule(s)
        assert np.isfinite(s.depth).all() and s.rgb.std() > 5


def test_a_seed_gives_the_same_images_and_another_seed_others():
    a = generate_sample(GeneratorParams(n=2, styles="real", **SMALL), 1)
    b = generate_sample(GeneratorParams(n=2, styles="real", **SMALL), 1)
    c = generate_sample(GeneratorParams(n=2, seed=5, styles="real", **SMALL), 1)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.boxes, b.boxes) and a.meta == b.meta
    assert not np.array_equal(a.rgb, c.rgb)


def test_real_is_the_default_and_classic_records_no_styles():
    assert GeneratorParams().styles == "real"
    s = generate_sample(GeneratorParams(n=1, styles="classic", **SMALL), 0)
    assert "styles" not in s.meta
    assert set(s.meta["intrinsics"]) == {"fx", "fy", "cx", "cy"}


def _styles_seen(params: GeneratorParams) -> list[dict]:
    return [s.meta["styles"] for s in generate(params)]


@pytest.mark.parametrize("family", FAMILIES)
def test_leave_out_and_only_make_the_sets_of_the_transfer_protocol(family):
    key = {"face_frame": "construction", "filled": "shelves", "bar": "handles"}.get(family)
    train = _styles_seen(GeneratorParams(n=12, seed=2, styles="real", leave_out=family, **SMALL))
    test = _styles_seen(GeneratorParams(n=12, seed=3, styles="real", only=family, **SMALL))
    if key is None:  # a front style: no door or drawer of the training set has it
        assert all(family not in (t["doors"], t["drawers"]) for t in train)
        assert all(t["doors"] == family for t in test)
    else:
        assert all(t.get(key) != family for t in train)
        if family != "filled":  # only pieces with open compartments can show filled ones
            assert all(t.get(key) == family for t in test)
        else:
            assert any(t.get(key) == family for t in test)


def test_style_choices_are_checked_with_the_key_named():
    with pytest.raises(ConfigError, match="styles: unknown mix"):
        GeneratorParams(styles="baroque")
    with pytest.raises(ConfigError, match="leave_out: unknown style"):
        GeneratorParams(styles="real", leave_out="gothic")
    with pytest.raises(ConfigError, match="only: needs a mix"):
        GeneratorParams(styles="classic", only="shaker")
    assert resolve("real", only="raised").fronts["raised"] == 1.0
    assert resolve("real", leave_out="bar").handles["bar"] == 0.0


def test_doors_open_every_way_and_the_attributes_survive_the_dataset_files(tmp_path):
    samples = list(generate(GeneratorParams(n=24, seed=4, styles="real", **SMALL)))
    hinges = {a["hinge"] for s in samples for a in s.attrs if "hinge" in a}
    assert hinges == {"left", "right", "top", "bottom"}  # side-hung and flaps
    write_dataset(tmp_path, samples)
    back = load_dataset(tmp_path)
    for s, r in zip(samples, back, strict=True):
        assert len(r.attrs) == len(s.attrs) and r.meta["styles"] == s.meta["styles"]
        for a, b in zip(s.attrs, r.attrs, strict=True):
            assert a.get("hinge") == b.get("hinge") and a["motion"] == b["motion"]
            assert np.allclose(a["handles"], b["handles"], atol=0.01)


def test_bad_robot_fields_in_a_dataset_name_the_annotation(tmp_path):
    import json

    write_dataset(tmp_path, [generate_sample(GeneratorParams(n=1, styles="real", **SMALL), 0)])
    doc = json.loads((tmp_path / "annotations.json").read_text())
    doc["annotations"][0]["hinge"] = "up"
    (tmp_path / "annotations.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"annotation id=1: hinge 'up' is not one of"):
        load_dataset(tmp_path)


def test_end_panels_and_sinks_are_built_outside_every_element(monkeypatch):
    from dataclasses import replace

    import furniseg.data.styles as styles

    monkeypatch.setitem(styles.MIXES, "extras", replace(styles.REAL, side_panels=1.0, sink=1.0))
    monkeypatch.setitem(styles.MIXES, "bare", replace(styles.REAL, side_panels=0.0, sink=0.0))
    with_ = generate(GeneratorParams(n=12, seed=4, styles="extras", **SMALL))
    without = generate(GeneratorParams(n=12, seed=4, styles="bare", **SMALL))
    tops, nearer = [], 0
    for s, bare in zip(with_, without, strict=True):
        _check_rule(s)
        assert s.meta["styles"]["sides"] == "panels" and "sides" not in bare.meta["styles"]
        tops.append(s.meta["styles"].get("top"))
        # the same piece and camera: the panels add no element and move no box ...
        assert np.allclose(s.boxes, bare.boxes) and np.allclose(s.front_quad, bare.front_quad)
        # ... and stand just left of the front, where the bare piece shows what is behind it
        x0 = int(np.floor(s.front_quad[:, 0].min())) - 1
        y0, y1 = np.sort(s.front_quad[:, 1])[[1, 2]].astype(int)
        rows = slice(y0 + (y1 - y0) // 4, y1 - (y1 - y0) // 4)
        a, b = s.depth[rows, x0], bare.depth[rows, x0]
        ok = (a > 0) & (b > 0)
        nearer += bool(np.median(a[ok]) < np.median(b[ok]) - 0.05)
    assert "sink" in tops  # the kitchen units with a worktop
    assert nearer >= 9  # far away, a thin panel is under a pixel wide
