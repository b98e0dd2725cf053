"""data=synthetic and data=coco: same samples, caching by parameters, config contract."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import furniseg.data.cache as cache
from furniseg.core.errors import ConfigError
from furniseg.core.registry import DATA
from furniseg.data.params import GeneratorParams
from furniseg.datagen import main as datagen_main

CONF = Path(__file__).resolve().parents[3] / "furniseg" / "conf"


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.id, x.stem, x.file_name) == (y.id, y.stem, y.file_name)
        assert np.array_equal(x.rgb, y.rgb) and np.array_equal(x.depth, y.depth)
        assert np.array_equal(x.boxes, y.boxes) and np.array_equal(x.labels, y.labels)
        assert np.array_equal(x.front_quad, y.front_quad)


def test_datagen_then_coco_equals_synthetic(tmp_path, capsys):
    assert datagen_main([f"out={tmp_path / 'dg'}", "n=3", "seed=1"]) == 0
    coco = DATA.build({"name": "coco", "root": str(tmp_path / "dg")}).load()
    synth = DATA.build(
        {"name": "synthetic", "n": 3, "seed": 1, "cache_dir": str(tmp_path / "c")}
    ).load()
    _same(coco, synth)


def test_cache_is_keyed_by_every_parameter_and_reused(tmp_path):
    ds = DATA.build({"name": "synthetic", "n": 2, "seed": 0, "cache_dir": str(tmp_path)})
    first = ds.load()
    (folder,) = tmp_path.iterdir()
    assert folder.name == f"synthetic-{GeneratorParams(n=2, seed=0).cache_key()}"
    stamp = (folder / "annotations.json").stat().st_mtime_ns
    _same(first, ds.load())
    assert (folder / "annotations.json").stat().st_mtime_ns == stamp  # not regenerated
    DATA.build(
        {"name": "synthetic", "n": 2, "seed": 0, "p_jpeg": 0.0, "cache_dir": str(tmp_path)}
    ).load()
    assert len(list(tmp_path.iterdir())) == 2  # a changed knob makes a new set
    assert GeneratorParams(n=2).cache_key() != GeneratorParams(n=3).cache_key()


def test_interrupted_generation_leaves_nothing(tmp_path, monkeypatch):
    real = cache.generate

    def interrupted(params):
        it = real(params)
        yield next(it)
        raise KeyboardInterrupt

    monkeypatch.setattr(cache, "generate", interrupted)
    ds = DATA.build({"name": "synthetic", "n": 3, "seed": 0, "cache_dir": str(tmp_path)})
    with pytest.raises(KeyboardInterrupt):
        ds.load()
    assert list(tmp_path.iterdir()) == []


def test_datagen_never_wipes_a_folder_that_is_not_a_dataset(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("keep me")
    assert datagen_main([f"out={tmp_path}", "n=1"]) == 2
    assert "is not a dataset folder" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "keep me"
    assert datagen_main([f"out={tmp_path / 'ds'}", "n=1"]) == 0
    assert datagen_main([f"out={tmp_path / 'ds'}", "n=2"]) == 0  # an earlier set is replaced
    assert len(list((tmp_path / "ds" / "rgb").iterdir())) == 2


def test_coco_requires_root():
    with pytest.raises(ConfigError, match="root: required"):
        DATA.build({"name": "coco"}).load()


@pytest.mark.parametrize("group", ["data", "test_data"])
@pytest.mark.parametrize("option", ["synthetic", "coco"])
def test_yaml_keys_are_plugin_parameters(group, option):
    cfg = yaml.safe_load((CONF / group / f"{option}.yaml").read_text())
    plugin = DATA.build(cfg)  # raises ConfigError on an unknown key or a wrong type
    assert plugin.plugin_name == option


def test_synthetic_defaults_are_the_generator_defaults_but_for_the_angled_share():
    """The main job's built-in set is the generator's default set, but a quarter of it seen
    at an angle; the generator (and ``furniseg.datagen``) looks head-on unless asked."""
    for group in ("data", "test_data"):
        cfg = yaml.safe_load((CONF / group / "synthetic.yaml").read_text())
        assert DATA.build(cfg).params() == GeneratorParams(angled=0.25)
    assert GeneratorParams().angled == 0.0


def test_bad_datagen_arguments_exit_2_with_one_line(tmp_path, capsys):
    for argv in (
        ["n=4"],
        [f"out={tmp_path}", "n=abc"],
        [f"out={tmp_path}", "colour=red"],
        ["oops"],
    ):
        assert datagen_main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("furniseg.datagen: ")
    r = subprocess.run(
        [sys.executable, "-m", "furniseg.datagen", f"out={tmp_path}", "n=0"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.strip() == "furniseg.datagen: n: must be >= 1 (got 0)"
