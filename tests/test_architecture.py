"""The layout of furniseg/, read from its imports (at module level and inside functions):
no import cycle; no import that runs up a floor (the method, ``furniseg.core``, imports
nothing of the run machinery, ``furniseg.app``); no plugin module imports another kind's."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "furniseg"

#: floors, bottom up: a module imports from its own floor or the ones below
FLOORS = {
    "furniseg": 0,  # the package's face: its version
    "furniseg.ops": 0,  # image and box operations any kind may use
    "furniseg.core": 1,  # the method
    "furniseg.data": 2,  # the generator of the built-in set
    "furniseg.plugins": 2,
    "furniseg.app": 3,  # the run machinery
    "furniseg.__main__": 4,  # the commands
    "furniseg.predict": 4,
    "furniseg.compare": 4,
    "furniseg.datagen": 4,
}


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module(p): p for p in sorted(ROOT.rglob("*.py"))}


def _imports(path: Path, known: set[str]) -> set[str]:
    """The furniseg modules ``path`` imports: ``from a.b import c`` is ``a.b.c`` when that
    is a module, else ``a.b``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "furniseg"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] != "furniseg":
                continue
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if sub in known else node.module)
    return {m for m in out if m in known}


@functools.cache
def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(p, known) - {m} for m, p in mods.items()}


def _floor(mod: str) -> int:
    best = max((k for k in FLOORS if mod == k or mod.startswith(k + ".")), key=len)
    return FLOORS[best]


def _kind(mod: str) -> str | None:
    parts = mod.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "plugins" else None


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_floor() -> None:
    assert [m for m in _modules() if not any(m == k or m.startswith(k + ".") for k in FLOORS)] == []


def test_no_import_cycle() -> None:
    assert _cycles(_graph()) == []


def _imports_where(bad) -> list[tuple[str, str]]:
    """Every (importer, imported) pair of furniseg modules for which ``bad`` holds."""
    return sorted((a, b) for a, bs in _graph().items() for b in bs if bad(a, b))


def test_no_import_runs_up_a_floor() -> None:
    assert _imports_where(lambda a, b: _floor(b) > _floor(a)) == []


def test_no_plugin_imports_another_kinds_module() -> None:
    assert _imports_where(lambda a, b: _kind(a) and _kind(b) and _kind(a) != _kind(b)) == []


def test_the_generator_and_the_method_import_no_plugin() -> None:
    bad = _imports_where(
        lambda a, b: _floor(a) <= 2 and not a.startswith("furniseg.plugins") and _kind(b)
    )
    assert bad == []


@pytest.mark.parametrize(
    ("graph", "expect"),
    [
        ({"a": {"b"}, "b": {"a"}, "c": set()}, [["a", "b"]]),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set()}, []),
    ],
)
def test_the_cycle_finder_finds_cycles(graph: dict[str, set[str]], expect: list) -> None:
    assert _cycles(graph) == expect
