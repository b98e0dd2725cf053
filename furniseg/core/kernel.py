"""The compiled chain, composed from the compiled pieces of the configured terms and moves.

Each energy term and move kernel that has a compiled twin declares it beside its reference
code (``fast_spec`` returns a :class:`CompiledTerm` or :class:`CompiledMove` and the
parameters it reads). :func:`compose` writes one small Python module that calls exactly
those pieces -- term by term and move by move, unrolled, no dispatch on codes -- and
imports it. The module is a file in the kernel cache (``FURNISEG_KERNEL_DIR``, else
``$XDG_CACHE_HOME/furniseg/kernels``), so numba caches its machine code like any other
module's: a composition compiles once per machine (about 10 s), then loads in well under a
second. The file's name is a hash of the generator, the building blocks and every piece's
module source, so editing a piece composes a fresh kernel.

The pieces' signatures (all ``@njit`` functions defined at the top of a module):

* a term with running sums keeps three of them in ``cs[t, 0:3]`` (the candidate's in
  ``cs[t, 3:6]``):

  - ``init(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, cs, t)``
    adds the sums of the state in the first ``k`` slots to the zeros of ``cs[t, 0:3]``;
  - ``change(ratio, inter, areas, widths, heights, probs, omega, par, rects, labs, k, kind,
    slot, new_r, new_l, cs, t)`` writes the sums after the move into ``cs[t, 3:6]``
    (``kind`` 0 adds ``new_r`` with label ``new_l``, 1 removes ``slot``, 2 puts ``new_r``
    into ``slot``); either may be None (sums that never change);
  - ``value(par, a0, a1, a2, k, omega) -> float``, the term from its sums at ``k`` elements.

* a term over the modularity tree (``tree=True``) has ``par[0]`` = the shape tolerance of its
  link matrix and only ``value(par, members, starts, m, rects, labs, widths, heights)`` over
  the ``m`` leaf clusters of the state (:func:`furniseg.core.modularity.clusters`);
  it must be >= 0 (the exact early reject bounds it by 0).

* a move: ``propose(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, par)
  -> (ok, kind, slot, new_r, new_l, log_q)``, drawing from the SplitMix64 state ``st`` with
  :func:`~furniseg.core.sampler_kernel.rand` / ``randint`` in the order of its reference
  ``propose``; ``ok`` False when the move is impossible from this state. ``nb_ptr, nb_idx``
  are the neighbour lists of :meth:`EnergyContext.neighbours` at the IoU in
  ``par[neighbours]`` (``neighbours`` = -1: the move reads none), ``labels_of`` a fixed
  label per rectangle for chains that do not sample labels (empty otherwise).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from furniseg.core.errors import ConfigError


@dataclass(frozen=True)
class CompiledTerm:
    """The compiled piece of an energy term (signatures in the module docstring)."""

    value: Callable[..., float]
    init: Callable[..., Any] | None = None
    change: Callable[..., Any] | None = None
    tree: bool = False


@dataclass(frozen=True)
class CompiledMove:
    """The compiled piece of a move kernel; ``neighbours``: index of the parameter holding
    the IoU of the neighbour lists it reads (-1: none)."""

    propose: Callable[..., tuple]
    neighbours: int = -1


_GENERATOR = "3"  # bump when the generated text changes
_LOADED: dict[str, ModuleType] = {}
_BY_PIECES: dict[tuple, ModuleType] = {}


def _where(fn: Callable[..., Any], what: str) -> tuple[str, str]:
    """(module, name) a generated module can import ``fn`` from."""
    py = getattr(fn, "py_func", None)
    if py is None:
        raise ConfigError(f"{what}: a compiled piece must be a numba @njit function, got {fn!r}")
    mod, name = py.__module__, py.__qualname__
    if "." in name or mod == "__main__" or getattr(sys.modules.get(mod), name, None) is not fn:
        raise ConfigError(
            f"{what}: a compiled piece must be an @njit function defined at the top of an "
            f"importable module (got {mod}.{name})"
        )
    return mod, name


def _args(*names: str) -> str:
    return ", ".join(names)


TABLES = ("ratio", "inter", "areas", "widths", "heights", "probs", "omega")


def source(terms: Sequence[CompiledTerm], moves: Sequence[CompiledMove]) -> str:
    """The text of the kernel module for these pieces, in this order."""
    imports: list[str] = []

    def use(fn: Callable[..., Any], alias: str, what: str) -> str:
        mod, name = _where(fn, what)
        imports.append(f"from {mod} import {name} as {alias}")
        return alias

    t_init, t_change, t_value = {}, {}, {}
    for t, piece in enumerate(terms):
        t_value[t] = use(piece.value, f"t{t}_value", f"energy term {t}")
        if not piece.tree:
            if piece.init is not None:
                t_init[t] = use(piece.init, f"t{t}_init", f"energy term {t}")
            if piece.change is not None:
                t_change[t] = use(piece.change, f"t{t}_change", f"energy term {t}")
    m_propose = [use(m.propose, f"m{j}_propose", f"move {j}") for j, m in enumerate(moves)]
    trees = [t for t, p in enumerate(terms) if p.tree]
    tab = _args(*TABLES)
    L: list[str] = []
    add = L.append

    # --- init_caches -------------------------------------------------------------------
    add("@njit(cache=True)")
    add(
        f"def init_caches({tab}, sims, tw, tp, rects, labs, k, cs, adj, members, starts, n_m, use_g):  # noqa: E501"
    )
    add('    """Fresh caches of the state in the first k slots; (energy, early_ok)."""')
    add("    early_ok = True")
    for t in trees:
        add(f"    use_g[int(tp[{t}, 0])] = True")
        add(f"    early_ok = early_ok and tw[{t}] >= 0")
    if trees:
        add("    for g in range(sims.shape[0]):")
        add("        if use_g[g]:")
        add("            sim = sims[g]")
        add("            for i in range(k):")
        add("                msk = np.uint64(0)")
        add("                for j in range(k):")
        add("                    if sim[rects[i], rects[j]]:")
        add("                        msk |= ONE << np.uint64(j)")
        add("                adj[g, i] = msk")
        add("            n_m[g] = clusters(adj[g], k, members[g], starts[g])")
    add("    energy = 0.0")
    for t in range(len(terms)):
        add(f"    cs[{t}, :] = 0.0")
        if t in trees:
            add(f"    g = int(tp[{t}, 0])")
            add(
                f"    cs[{t}, 0] = {t_value[t]}(tp[{t}], members[g], starts[g], n_m[g], rects, labs, widths, heights)"
            )  # noqa: E501
            add(f"    cs[{t}, 6] = cs[{t}, 0]")
        else:
            if t in t_init:
                add(f"    {t_init[t]}({tab}, tp[{t}], rects, labs, k, cs, {t})")
            add(
                f"    cs[{t}, 6] = {t_value[t]}(tp[{t}], cs[{t}, 0], cs[{t}, 1], cs[{t}, 2], k, omega)"
            )  # noqa: E501
        add(f"    energy += tw[{t}] * cs[{t}, 6]")
    add("    return energy, early_ok")
    add("")
    add("")

    # --- price_move ------------------------------------------------------------------------
    # no reference counting: as an ordinary call its ~30 array arguments cost a reference-
    # count update each on every proposal (twice the chain's time); it allocates nothing
    add("@njit(cache=True, _nrt=False)")
    add(
        f"def price_move({tab}, sims, tw, tp, rects, labs, k, kind, slot, new_r, new_l, cand, cs, adj, n_adj, members, starts, n_m, use_g, early_ok, log_extra, temp, u):  # noqa: E501"
    )  # noqa: E501
    add('    """ΔE of a move, the candidate\'s caches left in cs/cand; +inf if rejected early."""')
    add("    nk = k + 1 if kind == 0 else (k - 1 if kind == 1 else k)")
    add("    bound = 0.0")
    for t in range(len(terms)):
        if t in trees:
            add(f"    bound -= tw[{t}] * cs[{t}, 6]")
            continue
        if t in t_change:
            add(
                f"    {t_change[t]}({tab}, tp[{t}], rects, labs, k, kind, slot, new_r, new_l, cs, {t})"
            )  # noqa: E501
        else:
            add(f"    cs[{t}, 3], cs[{t}, 4], cs[{t}, 5] = cs[{t}, 0], cs[{t}, 1], cs[{t}, 2]")
        add(
            f"    cs[{t}, 7] = {t_value[t]}(tp[{t}], cs[{t}, 3], cs[{t}, 4], cs[{t}, 5], nk, omega) - cs[{t}, 6]"
        )  # noqa: E501
        add(f"    bound += tw[{t}] * cs[{t}, 7]")
    add("    if early_ok:")
    add("        la_max = -bound / temp + log_extra")
    add("        if la_max < 0.0 and u >= np.exp(la_max):")
    add("            return np.inf")
    if trees:
        add("    n_g = sims.shape[0]")
        add("    for g in range(n_g):")
        add("        if use_g[g]:")
        add("            candidate_links(sims[g], adj[g], n_adj[g], kind, slot, new_r, rects, k)")
        add("    candidate_slots(cand, rects, labs, k, kind, slot, new_r, new_l)")
        add("    for g in range(n_g):")
        add("        if use_g[g]:")
        add("            n_m[g] = clusters(n_adj[g], nk, members[g], starts[g])")
    add("    d_e = 0.0")
    for t in range(len(terms)):
        if t in trees:
            add(f"    g = int(tp[{t}, 0])")
            add(
                f"    cs[{t}, 3] = {t_value[t]}(tp[{t}], members[g], starts[g], n_m[g], cand[0], cand[1], widths, heights)"
            )  # noqa: E501
            add(f"    cs[{t}, 7] = cs[{t}, 3] - cs[{t}, 6]")
        add(f"    d_e += tw[{t}] * cs[{t}, 7]")
    add("    return d_e")
    add("")
    add("")

    # --- accept_move -----------------------------------------------------------------------
    add("@njit(cache=True, _nrt=False)")
    add(
        "def accept_move(omega, tp, rects, labs, slot_of, cs, adj, n_adj, use_g, k, kind, slot, new_r, new_l):  # noqa: E501"
    )  # noqa: E501
    add('    """Apply the move last priced by price_move; the new k."""')
    add("    nk = k + 1 if kind == 0 else (k - 1 if kind == 1 else k)")
    for t in range(len(terms)):
        add(f"    cs[{t}, 0], cs[{t}, 1], cs[{t}, 2] = cs[{t}, 3], cs[{t}, 4], cs[{t}, 5]")
        if t in trees:
            add(f"    cs[{t}, 6] = cs[{t}, 3]")
        else:
            add(
                f"    cs[{t}, 6] = {t_value[t]}(tp[{t}], cs[{t}, 3], cs[{t}, 4], cs[{t}, 5], nk, omega)"
            )  # noqa: E501
    if trees:
        add("    for g in range(adj.shape[0]):")
        add("        if use_g[g]:")
        add("            for i in range(nk):")
        add("                adj[g, i] = n_adj[g, i]")
    add("    apply_slots(rects, labs, slot_of, k, kind, slot, new_r, new_l)")
    add("    return nk")
    add("")
    add("")

    # --- the chain ------------------------------------------------------------------------
    add("@njit(cache=True)")
    add(
        f"def chain({tab}, sims, tw, tp, cum, log_mix, m_par, nb_ptr, nb_idx, labels_of, temps, steps, seed, start, max_k, late_from, patience, trace, best, final, late, proposed, accepted, out_k):  # noqa: E501"
    )  # noqa: E501
    add('    """The annealed chain; out_k = (best k, final k, temperatures run)."""')
    add("    n = areas.shape[0]")
    add("    st = np.zeros(1, dtype=np.uint64)")
    add("    st[0] = seed")
    add(
        f"    rects, labs, cand, slot_of, cs, adj, n_adj, members, starts, n_m, use_g = new_work(n, {len(terms)}, sims.shape[0], max_k + 2)"
    )  # noqa: E501
    add("    k = start.shape[0]")
    add("    for i in range(k):")
    add("        rects[i] = start[i] // 3")
    add("        labs[i] = start[i] % 3")
    add("        slot_of[rects[i]] = i")
    add(
        f"    energy, early_ok = init_caches({tab}, sims, tw, tp, rects, labs, k, cs, adj, members, starts, n_m, use_g)"
    )  # noqa: E501
    add("    best_e = energy")
    add("    best_k = k")
    add("    for i in range(k):")
    add("        best[i] = rects[i] * 3 + labs[i]")
    add(f"    n_moves = {len(moves)}")
    add("    n_temps = temps.shape[0]")
    add("    still = 0")
    add("    ti = 0")
    add("    while ti < n_temps:")
    add("        temp = temps[ti]")
    add("        best_before = best_e")
    add("        for _ in range(steps):")
    add("            u0 = rand(st)")
    add("            j = n_moves - 1")
    add("            for q in range(n_moves):")
    add("                if u0 < cum[q]:")
    add("                    j = q")
    add("                    break")
    add("            proposed[j] += 1")
    call = "ok, kind, slot, new_r, new_l, log_q = {}(st, n, k, max_k, rects, labs, slot_of, nb_ptr, nb_idx, labels_of, m_par[{}])"  # noqa: E501
    if len(m_propose) == 1:
        add("            " + call.format(m_propose[0], 0))
    for j, name in enumerate(m_propose if len(m_propose) > 1 else []):
        if j == 0:
            add(f"            if j == {j}:")
        elif j < len(m_propose) - 1:
            add(f"            elif j == {j}:")
        else:
            add("            else:")
        add("                " + call.format(name, j))
    add("            if not ok:")
    add("                continue")
    add("            u = rand(st)")
    add("            extra = log_q + log_mix[j]")
    add(
        f"            d_e = price_move({tab}, sims, tw, tp, rects, labs, k, kind, slot, new_r, new_l, cand, cs, adj, n_adj, members, starts, n_m, use_g, early_ok, extra, temp, u)"
    )  # noqa: E501
    add("            log_a = -d_e / temp + extra")
    add("            if not (log_a >= 0.0 or u < np.exp(log_a)):")
    add("                continue")
    add("            accepted[j] += 1")
    add(
        "            k = accept_move(omega, tp, rects, labs, slot_of, cs, adj, n_adj, use_g, k, kind, slot, new_r, new_l)"
    )  # noqa: E501
    add("            energy += d_e")
    add("            if energy < best_e:")
    add("                best_e = energy")
    add("                best_k = k")
    add("                for i in range(k):")
    add("                    best[i] = rects[i] * 3 + labs[i]")
    add("        still, last = frozen_stop(still, best_e < best_before, patience, ti, n_temps)")
    add("        if last == n_temps:")
    add("            out_k[2] = ti + 1")
    add("        for tj in range(ti, last):")
    add("            trace[tj] = energy")
    add("            if tj >= late_from:")
    add("                for i in range(k):")
    add("                    late[rects[i] * 3 + labs[i]] += 1")
    add("        ti = last")
    add("    for i in range(k):")
    add("        final[i] = rects[i] * 3 + labs[i]")
    add("    out_k[0] = best_k")
    add("    out_k[1] = k")
    add("    return best_e")

    head = [
        '"""A compiled chain generated by furniseg.core.kernel.compose; do not edit."""',
        "# ruff: noqa",
        "import numpy as np",
        "from numba import njit",
        "",
        "from furniseg.core.modularity import clusters",
        "from furniseg.core.sampler_kernel import (",
        "    ONE, apply_slots, candidate_links, candidate_slots, frozen_stop, new_work, rand,",
        ")",
        *imports,
        "",
        "",
    ]
    return "\n".join(head + L) + "\n"


def kernel_dir() -> Path:
    """Where composed kernels are written (and numba caches their machine code)."""
    env = os.environ.get("FURNISEG_KERNEL_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "furniseg" / "kernels"


def _fingerprint(text: str) -> str:
    """A hash of the generated text and of every module it imports compiled code from
    (numba's cache does not notice a callee's edit; a new file name does)."""
    h = hashlib.sha256(_GENERATOR.encode())
    h.update(text.encode())
    mods = ["furniseg.core.sampler_kernel", "furniseg.core.modularity"]
    mods += [ln.split()[1] for ln in text.splitlines() if ln.startswith("from ") and " as " in ln]
    for mod in sorted(set(mods)):
        path = getattr(sys.modules.get(mod) or importlib.import_module(mod), "__file__", None)
        h.update(mod.encode())
        if path:
            h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def _writable(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path, delete=True)
        probe.close()
        return path
    except OSError:
        fallback = Path(tempfile.gettempdir()) / f"furniseg-kernels-{os.getuid()}"
        fallback.mkdir(parents=True, exist_ok=True)
        return fallback


def compose(terms: Sequence[CompiledTerm], moves: Sequence[CompiledMove]) -> ModuleType:
    """The kernel module for these pieces: ``init_caches``, ``price_move``, ``accept_move``
    and ``chain`` (written and imported once per process, compiled once per machine)."""
    if not moves:
        raise ConfigError("moves: the compiled chain needs at least one move")
    # the sampler asks once per chain (the baseline: once per K): the same pieces get the
    # module already imported without hashing any source again
    pieces = (tuple(terms), tuple(moves))
    if pieces in _BY_PIECES:
        return _BY_PIECES[pieces]
    text = source(terms, moves)
    key = _fingerprint(text)
    if key in _LOADED:
        _BY_PIECES[pieces] = _LOADED[key]
        return _LOADED[key]
    name = f"furniseg_kernel_{key}"
    folder = _writable(kernel_dir())
    path = folder / f"{name}.py"
    if not path.is_file() or path.read_text() != text:
        tmp = folder / f".{name}.{os.getpid()}.tmp"
        tmp.write_text(text)
        os.replace(tmp, path)  # atomic: a concurrent process reads either nothing or all
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _LOADED[key] = module
    _BY_PIECES[pieces] = module
    return module
