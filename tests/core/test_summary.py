"""The end-of-run summary: the paper's table, or for protocol=full where the model went."""

from pathlib import Path

from furniseg.app.summary import summary_table


def test_cv_run_prints_its_row_beside_the_papers():
    m = {"structure/precision": 0.9, "structure/recall": 0.8, "structure/f1": 0.847}
    text = summary_table(m, {"protocol": {"name": "cv"}, "optimizer": {"name": "rjmcmc"}}, "abc")
    assert "furniseg rjmcmc, RGB" in text and " 90.0" in text and "paper 2017, RGB-D" in text
    assert text.splitlines()[-1] == "MLflow run: abc"


def test_full_run_says_where_the_model_is_and_how_to_use_it():
    text = summary_table({}, {"protocol": {"name": "full"}}, "abc", Path("/m/abc"))
    assert "  -  " not in text  # no table of dashes
    lines = text.splitlines()
    assert "model: /m/abc" in lines and "MLflow run: abc" in lines
    assert "python -m furniseg.predict model=/m/abc input=" in lines[-1]
