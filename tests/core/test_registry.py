import json
import shutil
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
        "front",
        "refine",
        "handles",
        "articulation",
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


@pytest.fixture(scope="module")
def toy_site(tmp_path_factory):
    """The toy plugin package from tests/ installed into a folder of its own."""
    # installed from a copy: a build leaves metadata beside the sources, which would make
    # the package's entry points visible to every later test that has tests/toy_plugin on
    # its path
    src = tmp_path_factory.mktemp("toy") / "src"
    shutil.copytree(Path(__file__).parents[1] / "toy_plugin", src)
    target = src.parent / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(src)],
        check=True,
        capture_output=True,
    )  # fmt: skip
    return target


def _run_with(site: Path, code: str, **env: str) -> str:
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", **env}
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_third_party_plugin_through_entry_point(toy_site):
    """Use an edge detector of the installed toy package from a config."""
    out = _run_with(toy_site, """
        from furniseg.core.registry import EDGES
        det = EDGES.build({"name": "toy_edges", "level": 0.5})
        print(type(det).__module__, det.level)
    """)  # fmt: skip
    assert out.split() == ["furniseg_toy.edges", "0.5"]
    assert "toy_edges" not in EDGES.names()  # not installed in this process


def test_a_third_party_term_and_move_run_compiled_in_the_chain(toy_site, tmp_path):
    """The toy package's energy term and move, named in the config beside the built-in
    ones, run in the compiled chain through their compiled twins, draw for draw the
    chain of the reference path."""
    out = _run_with(toy_site, """
        import json, sys
        import numpy as np
        from furniseg.app.config import compose
        from furniseg.core import sampler
        from furniseg.core.energy import EnergyContext, random_pool
        from furniseg.core.pipeline import build_components
        from furniseg.core.registry import ENERGY, MOVES
        terms = dict(compose(["+energy=full"])["energy"]["terms"])
        terms["toy_squareness"] = {"weight": 0.5}
        moves = {"exchange": {"weight": 0.6}, "birth": {"weight": 0.2},
                 "death": {"weight": 0.1}, "toy_relabel": {"weight": 0.1}}
        t = build_components(terms, ENERGY, "energy.terms")
        m = build_components(moves, MOVES, "moves.kernels")
        ctx = EnergyContext.from_pool(random_pool(80, seed=3), max_elements=20)
        temps = sampler.Schedule(2.0, 0.01, 0.7, 300).temperatures()
        fast = sampler.run_fast(ctx, t, m, temps, 300, 5, [0])
        ref = sampler.run_reference(ctx, t, m, temps, 300, 5, [0])
        kernels = [n for n in sys.modules if n.startswith("furniseg_kernel_")]
        src = sys.modules[kernels[0]].__file__
        print(json.dumps({
            "backend": fast.backend, "same": fast.proposed == ref.proposed
            and fast.accepted == ref.accepted and fast.final_entries == ref.final_entries
            and bool(np.allclose(fast.trace, ref.trace, atol=1e-9)),
            "accepted": fast.accepted, "kernel": open(src).read()}))
    """, FURNISEG_KERNEL_DIR=str(tmp_path))  # fmt: skip
    got = json.loads(out)
    assert got["backend"] == "fast" and got["same"]
    assert got["accepted"]["toy_relabel"] > 0
    assert "from furniseg_toy.chain import squareness_change" in got["kernel"]
    assert "from furniseg_toy.chain import relabel_propose" in got["kernel"]
    assert list(tmp_path.glob("furniseg_kernel_*.py"))  # written to the kernel folder


def test_a_kinds_registry_folder_and_config_group_share_its_name():
    from pathlib import Path

    import furniseg

    root = Path(furniseg.__file__).parent
    folders = {p.name for p in (root / "plugins").iterdir() if (p / "__init__.py").is_file()}
    assert folders == set(REGISTRIES)
    groups = {p.name for p in (root / "conf").iterdir() if p.is_dir()}
    assert set(REGISTRIES) <= groups  # energy's group holds presets of the energy's terms
