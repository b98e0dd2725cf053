"""Trained models: save/load round trips (tiny and real plugins), the versioned format's
checks, the size limit, and loading through a real MLflow store by run id."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from furniseg_toy import tiny as T

from furniseg.app import model as M
from furniseg.core.errors import ConfigError, InputError
from furniseg.core.pipeline import Pipeline


@pytest.fixture(scope="module")
def pipe():
    return T.fitted(use_depth=True)


@pytest.fixture()
def saved(pipe, tmp_path):
    return M.save_model(pipe, tmp_path / "model")


def same_predictions(a: Pipeline, b: Pipeline, samples) -> None:
    for s in samples:
        pa, pb = a.predict(s).elements, b.predict(s).elements
        np.testing.assert_array_equal(pa.boxes, pb.boxes)
        np.testing.assert_array_equal(pa.labels, pb.labels)
        np.testing.assert_array_equal(pa.probs, pb.probs)
        np.testing.assert_array_equal(pa.confidence, pb.confidence)


def test_round_trip_keeps_predictions_and_state_types(pipe, saved):
    loaded = M.load_model(str(saved))
    assert loaded.fitted_ and loaded.cfg == pipe.cfg and loaded.use_depth
    w0, w1 = pipe.plugins["weighting"], loaded.plugins["weighting"]
    assert type(w1.classes_) is tuple and w1.classes_ == w0.classes_
    assert type(w1.mean_area_) is np.float64 and w1.mean_area_ == w0.mean_area_
    assert type(w1.n_fit_) is int and w1.n_fit_ == w0.n_fit_
    np.testing.assert_array_equal(w1.info_["counts"], w0.info_["counts"])
    assert w1.info_["names"] == list(("door", "drawer", "shelf")) and w1.info_["nested"] == {
        "ok": True
    }
    np.testing.assert_array_equal(w1.model_.coef_, w0.model_.coef_)
    assert loaded.plugins["edges"].scale_ == pipe.plugins["edges"].scale_
    same_predictions(pipe, loaded, [T.furniture(i) for i in range(40, 44)])


def test_layout_prefers_arrays_and_json_to_pickle(saved):
    meta = json.loads((saved / "model.json").read_text())
    assert meta["format_version"] == M.FORMAT_VERSION and meta["furniseg_version"] == M.__version__
    assert "trusted" in meta["note"]
    files = sorted(p.name for p in saved.iterdir())
    # the scalar-only edge state needs neither arrays nor pickle; only the estimator is pickled
    assert files == ["edges.json", "model.json", "weighting.json", "weighting.npz", "weighting.pkl"]
    tree = json.loads((saved / "weighting.json").read_text())
    assert tree["model_"]["$pickle"] and tree["model_"]["type"].endswith("LogisticRegression")
    assert "$array" in tree["prior_"] and tree["n_fit_"] > 10
    assert sum(p.stat().st_size for p in saved.iterdir()) < M.MAX_MODEL_BYTES


def test_save_model_takes_a_path_string(pipe, tmp_path):
    M.save_model(pipe, str(tmp_path / "m"))
    assert (tmp_path / "m" / "model.json").is_file()
    # the model.json itself names the model too
    assert M.load_model(tmp_path / "m" / "model.json").model_dir_ == str(tmp_path / "m")


def _edit_meta(folder: Path, fn) -> None:
    meta = json.loads((folder / "model.json").read_text())
    fn(meta)
    (folder / "model.json").write_text(json.dumps(meta))


def test_a_folder_that_is_not_a_model(tmp_path):
    (tmp_path / "photos").mkdir()
    (tmp_path / "photos" / "a.png").write_bytes(b"x")
    with pytest.raises(InputError, match="not a furniseg model"):
        M.load_model(tmp_path / "photos")
    (tmp_path / "photos" / "model.json").write_text("{not json")
    with pytest.raises(InputError, match="not readable JSON"):
        M.load_model(tmp_path / "photos")
    (tmp_path / "photos" / "model.json").write_text(json.dumps({"hello": 1}))
    with pytest.raises(InputError, match="not a furniseg model description"):
        M.load_model(tmp_path / "photos")
    with pytest.raises(InputError, match="no such folder"):
        M.load_model(tmp_path / "nothing" / "here")


def test_missing_and_corrupt_parts(saved):
    npz = saved / "weighting.npz"
    data = npz.read_bytes()
    npz.write_bytes(data[:-10] + b"0123456789")
    with pytest.raises(InputError, match=r"weighting\.npz is corrupt"):
        M.load_model(saved)
    npz.unlink()
    with pytest.raises(InputError, match=r"missing part weighting\.npz"):
        M.load_model(saved)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m.update(format_version=99), "format version 99"),
        (lambda m: m.update(format_version=3), "format version 3, this furniseg reads version 4"),
        (lambda m: m.update(furniseg_version="0.0.1"), "saved by furniseg '0.0.1'"),
        (lambda m: m["components"].pop("edges"), "components differ"),
        (
            lambda m: m["components"]["weighting"].update(plugin="shape_only"),
            "saved as plugin 'shape_only'",
        ),
        (
            lambda m: m["config"]["weighting"].update(name="no_such_plugin"),
            "config no longer builds",
        ),
        (
            lambda m: m["components"]["weighting"]["files"]["pkl"].update(name="../evil.pkl"),
            "outside the model folder",
        ),
    ],
)
def test_format_checks(saved, edit, message):
    _edit_meta(saved, edit)
    with pytest.raises(InputError, match=message):
        M.load_model(saved)


def test_size_limit_leaves_no_model(pipe, tmp_path, monkeypatch):
    monkeypatch.setattr(M, "MAX_MODEL_BYTES", 100)
    with pytest.raises(ConfigError, match="above the 0 MB limit|above the"):
        M.save_model(pipe, tmp_path / "big")
    assert not (tmp_path / "big" / "model.json").exists()
    assert not list((tmp_path / "big").iterdir())


def test_interrupted_save_is_not_a_model(pipe, saved):
    # a re-save first removes model.json, so a crash half-way leaves no stale description
    (saved / "model.json").unlink()
    with pytest.raises(InputError, match="not a furniseg model"):
        M.load_model(saved)


def test_load_by_mlflow_run_id(pipe, saved, tmp_path, monkeypatch):
    from furniseg.app.tracking import Run

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    with pytest.raises(InputError, match="no MLflow database"):
        M.load_model("0" * 32)
    run = Run(None, "furniseg-test")
    run.log_artifacts(saved, "model")
    run.set_tags({"furniseg.model_dir": str(saved)})
    run.end()
    samples = [T.furniture(i) for i in (60, 61)]
    by_tag = M.load_model(run.id)
    assert by_tag.model_dir_ == str(saved)
    same_predictions(pipe, by_tag, samples)
    # the folder is gone (another machine): the run's own artifact is downloaded instead
    for f in saved.iterdir():
        f.unlink()
    by_artifact = M.load_model(run.id)
    assert by_artifact.model_dir_ == f"runs:/{run.id}/model"
    same_predictions(pipe, by_artifact, samples)
    with pytest.raises(InputError, match="no such model folder or MLflow run"):
        M.load_model("f" * 32)
    bare = Run(None, "furniseg-test")
    bare.end()
    with pytest.raises(InputError, match="no 'model' artifact"):
        M.load_model(bare.id)


def test_real_plugins_round_trip(tmp_path):
    """The configured default plugins (canny, hough, line_pairs, split_merge, shape_only,
    rjmcmc, the full energy) survive save/load with identical predictions."""
    from furniseg.app.config import compose

    cfg = compose(
        [
            "+energy=full",
            "depth=on",
            "optimizer.steps_per_temp=20",
            "optimizer.alpha=0.7",
            "edges=canny",
            "weighting=shape_only",
            "front.long_side=200",
        ]
    )
    pipe = Pipeline(cfg).fit([T.furniture(i, 150, 200) for i in range(12)])
    loaded = M.load_model(M.save_model(pipe, tmp_path / "real"))
    same_predictions(pipe, loaded, [T.furniture(i, 150, 200) for i in (70, 71)])


def test_versions_recorded_and_a_change_warned_on_load(pipe, saved, caplog):
    import cv2
    import sklearn

    meta = json.loads((saved / "model.json").read_text())
    v = meta["versions"]
    assert v["numpy"] == np.__version__ and v["scikit-learn"] == sklearn.__version__
    assert v["opencv"].startswith(cv2.__version__) and v["furniseg"] == M.__version__
    from furniseg.app.versions import machine

    assert meta["machine"] == machine()  # recorded, not compared: no warning on another CPU
    with caplog.at_level("WARNING", logger="furniseg.model"):
        M.load_model(saved)  # the same install: nothing to say
    assert not [r for r in caplog.records if "library versions" in r.getMessage()]
    _edit_meta(saved, lambda m: m["versions"].update(opencv="0.0.1", gone="1.0"))
    with caplog.at_level("WARNING", logger="furniseg.model"):
        loaded = M.load_model(saved)  # still loads and predicts the same
    (rec,) = [r for r in caplog.records if "library versions" in r.getMessage()]
    assert f"opencv 0.0.1 -> {v['opencv']}" in rec.getMessage() and "gone" not in rec.getMessage()
    same_predictions(pipe, loaded, [T.furniture(40)])
