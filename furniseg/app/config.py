"""Composing and validating configs outside Hydra's launch (for a clean exit-2 message
before any job starts, and for tests and tools that need a config)."""

from __future__ import annotations

import re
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
def _hydra_session(overrides: Sequence[str] = ()) -> Iterator[Any]:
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
                raise ConfigError(_explain(exc, overrides)) from exc
    finally:
        GlobalHydra.instance().clear()


def compose(overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Compose the config tree with Hydra's compose API; errors become ConfigError."""
    from hydra import compose as hcompose
    from omegaconf import OmegaConf

    with _hydra_session(overrides):
        cfg = hcompose("config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def _explain(exc: BaseException, overrides: Sequence[str]) -> str:
    """One line for Hydra's error about ``overrides`` that names the key or the option and
    lists what is allowed (Hydra's first line, "Could not override 'data.nn'.", names neither
    the reason nor the keys there are)."""
    text = str(exc)
    missing = re.search(r"Could not find '([^']+)/([^'/]+)'", text)
    if missing:
        group, option = missing.groups()
        options = group_options(group)
        if options:
            return f"{group}={option}: no config {group}/{option}; {group} is one of: " + ", ".join(
                options
            )
    cause = str(exc.__cause__ or "")
    key = re.search(r"full_key: (\S+)", cause)
    if key and "not in struct" in cause:
        full = key.group(1)
        parent = full.rpartition(".")[0]
        others = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") != full]
        allowed = _keys_at(parent, others)
        if allowed is not None:
            return f"{full}: no such key; allowed: {', '.join(allowed)}"
    first = _first_line(exc)
    return f"{first} ({_first_line(exc.__cause__)})" if exc.__cause__ else first


def _keys_at(path: str, overrides: Sequence[str]) -> list[str] | None:
    """The keys of the config node at ``path`` ("" for the top), composed with
    ``overrides`` (inside a Hydra session); None when it does not compose."""
    from hydra import compose as hcompose
    from omegaconf import DictConfig, OmegaConf

    try:
        cfg = hcompose("config", overrides=list(overrides))
        node = OmegaConf.select(cfg, path) if path else cfg
    except Exception:
        return None
    return sorted(str(k) for k in node.keys()) if isinstance(node, DictConfig) else None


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
    _check_sections(cfg)
    Pipeline(cfg)
    for where in ("data", "test_data"):
        if cfg.get(where):
            _check_dataset(cfg[where], where)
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

    with _hydra_session(overrides) as gh:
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


_DEFAULTS: dict[str, Any] = {}


def _check_sections(cfg: dict[str, Any]) -> None:
    """A section (a mapping in the shipped config: ``front``, ``protocol``, ...) given a
    plain value, or a value given a mapping, is a config error that names the key; within a
    config group's option (``edges``, ``data``, ...) the plugin checks its own parameters."""
    if not _DEFAULTS:
        _DEFAULTS.update(compose(["+energy=full"]))
    for key, default in _DEFAULTS.items():
        if key in cfg:
            _check_shape(default, cfg[key], key, deep=not group_options(key))


def _check_shape(default: Any, value: Any, where: str, deep: bool) -> None:
    if isinstance(default, dict) and not isinstance(value, dict):
        keys = ", ".join(sorted(default))
        raise ConfigError(
            f"{where}={value!r}: {where} is a section, not a value; set its keys as "
            f"{where}.KEY=VALUE (keys: {keys})"
        )
    if not isinstance(default, dict) and isinstance(value, dict) and default is not None:
        raise ConfigError(f"{where}: expected a value like {default!r}, got a section {value!r}")
    if deep and isinstance(default, dict):
        for k, d in default.items():
            if k in value:
                _check_shape(d, value[k], f"{where}.{k}", deep)


def _check_dataset(node: dict[str, Any], where: str) -> None:
    """The dataset plugin built and its parameters checked, nothing loaded: its errors name
    the key in full (``data.n``), before any run is started."""
    from furniseg.core.registry import DATA

    ds = DATA.build(node, where=where)
    try:
        ds.check()
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from exc
