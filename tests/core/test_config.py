"""Every option of every config group composes and builds; bad configs stop with exit 2."""

import inspect
import os
import subprocess
import sys
from importlib import resources

import pytest

from furniseg.app.config import compose, expand_sweep, group_options, validate
from furniseg.core import registry as R
from furniseg.core.errors import ConfigError
from furniseg.core.pipeline import Pipeline

PLUGIN_GROUPS = {
    "edges": R.EDGES,
    "lines": R.LINES,
    "proposer": R.PROPOSER,
    "augment": R.AUGMENT,
    "weighting": R.WEIGHTING,
    "objectness": R.OBJECTNESS,
    "optimizer": R.OPTIMIZER,
    "refine": R.REFINE,
    "handles": R.HANDLES,
    "articulation": R.ARTICULATION,
    "data": R.DATA,
    "test_data": R.DATA,
}
CONF = resources.files("furniseg.conf")


def _groups():
    return sorted(
        p.name for p in CONF.iterdir() if p.is_dir() and p.name not in ("hydra", "__pycache__")
    )


def _cases():
    for group in _groups():
        for option in group_options(group):
            yield group, option


@pytest.mark.parametrize(("group", "option"), list(_cases()))
def test_every_option_composes_and_builds(group, option):
    prefix = "+" if group in ("energy", "experiment", "row") else ""
    overrides = [f"{prefix}{group}={option}"]
    if group not in ("energy", "experiment"):
        overrides.append("+energy=full")
    cfg = compose(overrides)
    if group in PLUGIN_GROUPS:
        node = cfg[group]
        obj = PLUGIN_GROUPS[group].build(node, where=group)
        # every YAML key is a parameter of the plugin, and the plugin stores it unchanged
        for key, val in node.items():
            if key != "name":
                assert getattr(obj, key) == val, f"{group}/{option}: {key}"
        # and every parameter is in the YAML (the pipeline fills use_depth and n_jobs), so
        # `group.key=value` overrides it without Hydra's '+'
        params = inspect.signature(type(obj).__init__).parameters
        missing = sorted(set(params) - {"self", "use_depth", "n_jobs"} - set(node))
        assert not missing, f"{group}/{option}: not in the YAML: {missing}"
    if group not in ("data", "test_data", "experiment", "protocol"):
        Pipeline(cfg)


def test_depth_group_and_energy_not_in_defaults():
    assert group_options("depth") == ["off", "on"]
    cfg = compose([])
    assert cfg["depth"]["enabled"] is False and "energy" not in cfg
    with pytest.raises(ConfigError, match="no energy preset: add \\+energy=PRESET, one of: .*full"):
        validate(cfg)


def test_depth_off_gives_no_depth_to_plugins():
    pipe = Pipeline(compose(["+energy=full", "depth=off"]))
    assert pipe.use_depth is False
    for p in pipe.plugins.values():
        assert getattr(p, "use_depth", False) is False


def _run(*args, cwd=None):
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [sys.executable, "-m", "furniseg", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=cwd,
    )


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        ((), r"no energy preset: add \+energy=PRESET, one of: .*full"),
        (("+energy=nope",), r"energy/nope"),
        (("+energy=full", "edges=nope"), r"edges/nope"),
        (("+energy=full", "edges.name=nope"), r"unknown edges plugin 'nope'; registered: .*canny"),
        (
            ("+energy=full", "+edges.lowthreshold=3"),
            r"edges\.lowthreshold: not a parameter of .*allowed",
        ),
        (("+energy=full", "protocol.folds=four"), r"protocol\.folds|folds"),
        (("+energy=full", "seedd=1"), r"seedd"),
        (
            ("+energy=full", "energy.terms.cover.weight=abc"),
            r"energy\.terms\.cover\.weight: expected a number",
        ),
        (("+energy=full", "seed=${nope}"), r"Interpolation key 'nope' not found"),
        # the key and what is allowed, not Hydra's "Could not override 'data.nn'."
        (("+energy=full", "data.nn=12"), r"^error: data\.nn: no such key; allowed: .*\bn\b.*seed"),
        (("+energy=full", "edges=nosuch"), r"edges=nosuch: .*edges is one of: canny, forest$"),
        (
            ("+energy=full", "edges=canny", "edges.lowthreshold=3"),
            r"edges\.lowthreshold: no such key; allowed: .*low_ratio",
        ),
        (("+energy=full", "seedd=1"), r"seedd: no such key; allowed: .*\bseed\b"),
        # a section given a plain value, a value given a section
        (("+energy=full", "artifacts=many"), r"artifacts='many': artifacts is a section.*overlays"),
        (("+energy=full", "+seed.x=1"), r"seed: expected a value like 0, got a section"),
        # a dataset's own check, named in full, before any run exists
        (("+energy=full", "data.n=-3"), r"^error: data\.n: must be >= 1 \(got -3\)$"),
    ],
)
def test_bad_config_exits_2_with_one_line(tmp_path, args, pattern):
    import re

    out = _run(*args, f"hydra.run.dir={tmp_path / 'hydra'}", cwd=tmp_path)
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "runs").exists()  # checked before any MLflow run is made


def test_expand_sweep_gives_every_job_of_a_sweep():
    assert expand_sweep(["+energy=full", "depth=on,off"]) == [["+energy=full", "depth=on,off"]]
    assert expand_sweep(["+energy=full", "depth=on,off"], multirun=True) == [
        ["+energy=full", "depth=on"],
        ["+energy=full", "depth=off"],
    ]
    # a preset that sets hydra.mode=MULTIRUN sweeps its own hydra.sweeper.params (glob too)
    jobs = expand_sweep(["+experiment=energy_ablation"])
    assert sorted(j[0] for j in jobs) == [f"energy={o}" for o in group_options("energy")]
    # the command line wins per key, as in Hydra's basic sweeper
    assert expand_sweep(["+experiment=energy_ablation", "energy=paper,full"]) == [
        ["energy=paper", "+experiment=energy_ablation"],
        ["energy=full", "+experiment=energy_ablation"],
    ]


def test_the_angled_preset_sees_every_image_at_an_angle_front_given_and_found():
    jobs = expand_sweep(["+experiment=angled"])
    assert sorted(" ".join(sorted(j[:2])) for j in jobs) == [
        f"depth={d} front={f}" for d in ("off", "on") for f in ("auto", "given")
    ]
    for job in jobs:
        cfg = compose(job)
        assert cfg["data"]["angled"] == 1.0 and cfg["tracking"]["experiment"] == "angled"
    assert compose(["+energy=full"])["data"]["angled"] == 0.25  # the default mix: a quarter


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (("-m", "+energy=full", "objectness.iterations=10,abc"), r"objectness\.iterations"),
        # the preset's own sweep, a value of it replaced on the command line
        (
            ("+experiment=energy_ablation", 'hydra.sweeper.params.energy="full,nope"'),
            r"energy/nope",
        ),
    ],
)
def test_a_sweep_with_one_bad_job_starts_none(tmp_path, args, pattern):
    import re

    out = _run(*args, cwd=tmp_path)
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and re.search(pattern, lines[0]), out.stderr
    assert list(tmp_path.iterdir()) == []  # no run directory, no MLflow store: nothing ran


def test_help_says_what_furniseg_is_and_names_the_other_commands(tmp_path):
    out = _run("--help", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert text.startswith("furniseg: segment the front of modular furniture")
    assert "+energy=PRESET is required" in text
    assert "edges: canny, forest" in text  # the config groups and their options
    for command in ("furniseg.predict", "furniseg.compare", "furniseg.datagen"):
        assert f"python -m {command}" in text
    assert not (tmp_path / "runs").exists()
