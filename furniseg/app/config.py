"""Composing and validating configs outside Hydra's launch (for a clean exit-2 message
before any job starts, and for tests and tools that need a config)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from typing import Any

from furniseg.core.errors import ConfigError

CONFIG_MODULE = "furniseg.conf"


def group_options(group: str) -> list[str]:
    """Options of a config group, from the YAML files shipped in the package."""
    root = resources.files(CONFIG_MODULE)
    node = root
    for part in group.split("/"):
        node = node / part
    if not node.is_dir():
        return []
    return sorted(p.name[:-5] for p in node.iterdir() if p.name.endswith(".yaml"))


@contextmanager
def _hydra_session() -> Iterator[Any]:
    """Hydra initialised on the shipped config tree for the body (any earlier global
    instance cleared first, and this one after); whatever the body raises other than a
    ConfigError becomes one, with its first line (Hydra and OmegaConf raise many types for
    a bad override, sweep or interpolation)."""
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    gh = GlobalHydra.instance()
    if gh.is_initialized():
        gh.clear()
    try:
        with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
            try:
                yield GlobalHydra.instance()
            except ConfigError:
                raise
            except Exception as exc:
                raise ConfigError(_first_line(exc)) from exc
    finally:
        GlobalHydra.instance().clear()


def compose(overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Compose the config tree with Hydra's compose API; errors become ConfigError."""
    from hydra import compose as hcompose
    from omegaconf import OmegaConf

    with _hydra_session():
        cfg = hcompose("config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def require_energy(cfg: dict[str, Any]) -> None:
    if cfg.get("energy") is None:
        raise ConfigError(
            "no energy preset: add +energy=PRESET, one of: " + ", ".join(group_options("energy"))
        )


def validate(cfg: dict[str, Any]) -> None:
    """Everything that can be checked without data: the energy preset, every plugin's
    name and parameters, the protocol."""
    from furniseg.core.pipeline import Pipeline

    require_energy(cfg)
    Pipeline(cfg)
    proto = cfg.get("protocol", {})
    if proto.get("name") == "cv":
        folds = proto.get("folds")
        if not isinstance(folds, int) or isinstance(folds, bool) or folds < 2:
            raise ConfigError(f"protocol.folds: expected an int >= 2, got {folds!r}")
    if proto.get("name") == "transfer" and not cfg.get("test_data"):
        raise ConfigError(
            "protocol=transfer needs test_data (e.g. test_data=coco test_data.root=DIR)"
        )
    if not isinstance(cfg.get("seed"), int):
        raise ConfigError(f"seed: expected an int, got {cfg.get('seed')!r}")
    if not isinstance(cfg.get("n_jobs"), int) or cfg["n_jobs"] == 0:
        raise ConfigError(f"n_jobs: expected a non-zero int, got {cfg.get('n_jobs')!r}")


def expand_sweep(overrides: Sequence[str], multirun: bool = False) -> list[list[str]]:
    """The override list of every job ``python -m furniseg [-m] OVERRIDES`` launches: one
    job unless ``multirun`` (``-m``) or the composed config's ``hydra.mode`` is MULTIRUN
    (as ``+experiment=...`` presets set); then the config's ``hydra.sweeper.params`` and
    the command line's sweeps combined as Hydra's basic sweeper does (the command line
    wins per key; ``glob()`` over a config group's options): ``a=1,2 b=x,y`` -> 4 lists."""
    from hydra import compose as hcompose
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    with _hydra_session() as gh:
        parser = OverridesParser.create(config_loader=gh.config_loader())
        parsed = parser.parse_overrides(list(overrides))
        fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
        hcfg = hcompose("config", overrides=fixed, return_hydra_config=True).hydra
        if not multirun and hcfg.mode != RunMode.MULTIRUN:
            return [list(overrides)]
        params = hcfg.sweeper.get("params")
        params = OmegaConf.to_container(params) if params else {}
        lines = [f"{k}={v}" for k, v in params.items()] + list(overrides)
        batches = BasicSweeper.split_arguments(parser.parse_overrides(lines), None)
        return [list(job) for batch in batches for job in batch]
