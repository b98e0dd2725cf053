import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from furniseg.core.errors import ConfigError
from furniseg.core.registry import EDGES, REGISTRIES, Registry


class _Thing:
    def __init__(
        self, alpha: float = 1.0, mode: str = "a", use_depth: bool = False, n: int = 3
    ) -> None:
        self.alpha, self.mode, self.use_depth, self.n = alpha, mode, use_depth, n


def test_register_build_and_context():
    reg = Registry("thing")
    reg.register("t")(_Thing)
    obj = reg.build({"name": "t", "alpha": 2}, use_depth=True)
    assert obj.alpha == 2 and obj.use_depth is True and obj.mode == "a"


def test_duplicate_name_is_an_error():
    reg = Registry("thing")
    reg.register("t")(_Thing)

    class Other(_Thing):
        pass

    with pytest.raises(KeyError, match="already registered"):
        reg.register("t")(Other)


def test_unknown_name_lists_what_exists():
    reg = Registry("thing")
    reg.register("t")(_Thing)
    with pytest.raises(ConfigError, match=r"unknown thing plugin 'x'; registered: t"):
        reg.build({"name": "x"})


def test_typo_and_wrong_type_name_the_key():
    reg = Registry("thing")
    reg.register("t")(_Thing)
    with pytest.raises(
        ConfigError,
        match=r"thing\.alpah: not a parameter of 't'; allowed: alpha, mode, n, use_depth",
    ):
        reg.build({"name": "t", "alpah": 1.0})
    with pytest.raises(ConfigError, match=r"thing\.n: expected int, got 'abc'"):
        reg.build({"name": "t", "n": "abc"})
    with pytest.raises(ConfigError, match="missing 'name'"):
        reg.build({"alpha": 1.0})


def test_every_kind_has_a_registry_named_as_its_folder():
    assert set(REGISTRIES) == {
        "data",
        "edges",
        "lines",
        "proposer",
        "augment",
        "weighting",
        "objectness",
        "energy",
        "moves",
        "optimizer",
    }


def test_third_party_plugin_through_entry_point(tmp_path):
    """Install the toy plugin package from tests/ into a folder and use it from a config."""
    src = Path(__file__).parents[1] / "toy_plugin"
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(src),
        ],
        check=True,
        capture_output=True,
    )
    code = textwrap.dedent("""
        from furniseg.core.registry import EDGES
        det = EDGES.build({"name": "toy_edges", "level": 0.5})
        print(type(det).__module__, det.level)
    """)
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.split() == ["furniseg_toy.edges", "0.5"]
    assert "toy_edges" not in EDGES.names()  # not installed in this process


def test_a_kinds_registry_folder_and_config_group_share_its_name():
    from pathlib import Path

    import furniseg

    root = Path(furniseg.__file__).parent
    folders = {p.name for p in (root / "plugins").iterdir() if (p / "__init__.py").is_file()}
    assert folders == set(REGISTRIES)
    groups = {p.name for p in (root / "conf").iterdir() if p.is_dir()}
    assert set(REGISTRIES) <= groups  # energy's group holds presets of the energy's terms
