"""One small registry per plugin kind, and ``build`` from a config node.

Plugin contract (all kinds), in the manner of scikit-learn estimators:

* ``__init__`` takes keyword parameters only, stores them and does nothing else; every
  parameter has a type annotation and a default, so a config can be checked against it.
* Learned state is set in ``fit(fronts)`` (where the kind learns) and ends in ``_``.
* A plugin whose ``__init__`` accepts ``use_depth`` is told whether depth is on; with
  depth off it must not read ``Front.depth`` (which is then None anyway).
* Fitted plugins can be saved: ``get_state() -> dict`` of arrays/JSON values and
  ``set_state(dict)`` (see ``furniseg.app.model``); the default pickles sklearn parts.

Kinds and what a plugin of each kind provides (see ``furniseg.core.interfaces``):
``data`` (``load() -> list[Sample]``), ``edges`` (``fit``, ``detect``), ``lines``
(``detect``), ``proposer`` (``propose``), ``augment`` (``augment``), ``weighting``
(``fit``, ``weigh``), ``objectness`` (``fit``, ``score``), ``energy`` (a term: ``total``,
``delta``), ``moves`` (``propose``), ``optimizer`` (``select``), ``front``
(``fit_samples``, ``find``), ``refine`` (``refine``), ``handles`` (``fit``, ``detect``),
``articulation`` (``fit_detected``, ``infer``). Each kind's name is its registry's, its
folder's under ``furniseg/plugins/`` and its config group's.

Third-party plugins arrive through the ``furniseg.plugins`` entry-point group: each entry
point names a module, imported on the first lookup, whose import registers its plugins.
"""

from __future__ import annotations

import importlib
import inspect
import types
import typing
from collections.abc import Callable, Mapping
from importlib.metadata import entry_points
from typing import Any

from furniseg.core.errors import ConfigError

ENTRY_POINT_GROUP = "furniseg.plugins"
_BUILTIN_MODULES = ("furniseg.plugins",)
_loaded = False


def load_plugins() -> None:
    """Import the built-in plugin package and every ``furniseg.plugins`` entry point."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for mod in _BUILTIN_MODULES:
        importlib.import_module(mod)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except Exception as exc:  # a broken third-party plugin must not hide the others
            raise ConfigError(
                f"plugin entry point {ep.name!r} ({ep.value}) failed to load: {exc}"
            ) from exc


class Registry:
    """Name -> class for one plugin kind. A duplicate name is an error."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, type] = {}

    def register(self, name: str | None = None) -> Callable[[type], type]:
        def deco(cls: type) -> type:
            key = name or getattr(cls, "name", None) or cls.__name__.lower()
            if key in self._items and self._items[key] is not cls:
                raise KeyError(
                    f"{self.kind} plugin {key!r} is already registered ({self._items[key]})"
                )
            self._items[key] = cls
            cls.plugin_name = key  # type: ignore[attr-defined]
            return cls

        return deco

    def get(self, name: str) -> type:
        load_plugins()
        if name not in self._items:
            raise ConfigError(
                f"unknown {self.kind} plugin {name!r}; registered: {', '.join(sorted(self._items)) or '(none)'}"
            )
        return self._items[name]

    def names(self) -> list[str]:
        load_plugins()
        return sorted(self._items)

    def __contains__(self, name: str) -> bool:
        load_plugins()
        return name in self._items

    def build(self, cfg: Mapping[str, Any] | None, where: str = "", **context: Any) -> Any:
        """Build a plugin from ``{name: ..., **params}``; ``context`` (e.g. ``use_depth``)
        is passed only to plugins whose ``__init__`` accepts it."""
        params = dict(to_plain(cfg) or {})
        where = where or self.kind
        name = params.pop("name", None)
        if name is None:
            raise ConfigError(f"{where}: missing 'name'; one of: {', '.join(self.names())}")
        cls = self.get(str(name))
        sig_params = init_parameters(cls)
        check_params(cls, params, where)
        for key, val in context.items():
            if key in sig_params and key not in params:
                params[key] = val
        return cls(**params)


def init_parameters(cls: type) -> dict[str, inspect.Parameter]:
    sig = inspect.signature(cls.__init__)
    return {k: p for k, p in sig.parameters.items() if k != "self" and p.kind is not p.VAR_KEYWORD}


def check_params(cls: type, params: Mapping[str, Any], where: str) -> None:
    """Every key must be an ``__init__`` parameter and match its annotation."""
    allowed = init_parameters(cls)
    hints = typing.get_type_hints(cls.__init__)
    for key, val in params.items():
        if key not in allowed:
            raise ConfigError(
                f"{where}.{key}: not a parameter of {cls.plugin_name!r}; allowed: "  # type: ignore[attr-defined]
                f"{', '.join(sorted(allowed)) or '(none)'}"
            )
        hint = hints.get(key)
        if hint is not None and not _matches(val, hint):
            raise ConfigError(
                f"{where}.{key}: expected {_hint_name(hint)}, got {val!r} ({type(val).__name__})"
            )


def _matches(val: Any, hint: Any) -> bool:
    if hint is Any:
        return True
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(val, h) for h in typing.get_args(hint))
    if hint is type(None):
        return val is None
    if origin is typing.Literal:
        return val in typing.get_args(hint)
    if origin in (list, tuple, typing.Sequence):
        return isinstance(val, list | tuple)
    if origin in (dict, typing.Mapping):
        return isinstance(val, dict)
    if hint is float:
        return isinstance(val, int | float) and not isinstance(val, bool)
    if hint is int:
        return isinstance(val, int) and not isinstance(val, bool)
    if isinstance(hint, type):
        return isinstance(val, hint)
    return True


def _hint_name(hint: Any) -> str:
    if typing.get_origin(hint) is typing.Literal:  # name the allowed values, not "Literal"
        return "one of " + ", ".join(repr(v) for v in typing.get_args(hint))
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def to_plain(cfg: Any) -> Any:
    """OmegaConf node -> plain Python containers (dicts/lists), anything else unchanged."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(cfg, DictConfig | ListConfig):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return cfg


DATA = Registry("data")
EDGES = Registry("edges")
LINES = Registry("lines")
PROPOSER = Registry("proposer")
AUGMENT = Registry("augment")
WEIGHTING = Registry("weighting")
OBJECTNESS = Registry("objectness")
ENERGY = Registry("energy")
MOVES = Registry("moves")
OPTIMIZER = Registry("optimizer")
FRONT = Registry("front")
REFINE = Registry("refine")
HANDLES = Registry("handles")
ARTICULATION = Registry("articulation")

REGISTRIES: dict[str, Registry] = {
    r.kind: r
    for r in (
        DATA,
        EDGES,
        LINES,
        PROPOSER,
        AUGMENT,
        WEIGHTING,
        OBJECTNESS,
        ENERGY,
        MOVES,
        OPTIMIZER,
        FRONT,
        REFINE,
        HANDLES,
        ARTICULATION,
    )
}
