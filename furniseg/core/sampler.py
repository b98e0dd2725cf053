"""The rjMCMC loop with simulated annealing (paper §3.2.1, Eq. 12-19).

Acceptance (Metropolis-Hastings-Green, target tempered as π^(1/T), proposal ratio not):

    log a = -ΔE / T + log q(S | S*) - log q(S* | S) + log p_reverse - log p_forward

where the kernel's ``Move.log_q`` is the middle part and the last part comes from the
mixture weights (p_D / p_B for a birth, p_B / p_D for a death, 1 for an exchange).

Two paths run the same chain: :func:`run_reference` (readable Python over the term and
move objects; ``recompute=True`` prices each proposal by two full ``total`` evaluations,
the baseline of the benchmark) and :func:`run_fast` (one compiled kernel,
``furniseg.core.fast_kernel``-free: see ``_kernel`` below) for the built-in terms and moves.
Both draw from :class:`~furniseg.core.energy.SplitMix64` in the same order: mixture pick,
the kernel's draws, then always one uniform for the acceptance test -- so the same seed
gives the same chain.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from furniseg.core.energy import EnergyContext, EnergyTerm, MoveKernel, SplitMix64, State
from furniseg.core.errors import ConfigError
from furniseg.core.modularity import clusters, label_disagreement_fast, layout_spread_fast


@dataclass
class Schedule:
    """Geometric cooling: T_i = T0 α^i while T_i ≥ T_min, ``steps_per_temp`` proposals each."""

    T0: float
    T_min: float
    alpha: float
    steps_per_temp: int

    def temperatures(self) -> np.ndarray:
        if not (self.T0 > 0 and self.T_min > 0 and 0 < self.alpha < 1):
            raise ConfigError(
                f"optimizer: need T0 > 0, T_min > 0, 0 < alpha < 1; got T0={self.T0}, "
                f"T_min={self.T_min}, alpha={self.alpha}"
            )
        n = max(int(math.floor(math.log(self.T_min / self.T0) / math.log(self.alpha))) + 1, 1)
        return self.T0 * self.alpha ** np.arange(n, dtype=np.float64)

    @property
    def n_proposals(self) -> int:
        return len(self.temperatures()) * int(self.steps_per_temp)


@dataclass
class ChainResult:
    best_entries: list[int]
    best_energy: float
    final_entries: list[int]
    trace: np.ndarray  # current energy at the end of each temperature step
    proposed: dict[str, int]
    accepted: dict[str, int]
    seconds: float
    late_counts: dict[int, int] = field(default_factory=dict)  # entry -> late samples holding it
    n_late: int = 0
    backend: str = "reference"

    @property
    def proposals(self) -> int:
        return int(sum(self.proposed.values()))

    def info(self) -> dict[str, Any]:
        n = self.proposals
        acc = sum(self.accepted.values())
        return {
            "trace": self.trace,
            "acceptance": acc / n if n else 0.0,
            "acceptance_by_move": {
                k: (self.accepted[k] / v if v else 0.0) for k, v in self.proposed.items()
            },
            "proposals": n,
            "proposals_per_s": n / self.seconds if self.seconds > 0 else 0.0,
            "seconds": self.seconds,
            "backend": self.backend,
        }


def mixture(moves: list[MoveKernel]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Normalised mixture weights, their cumulative sums, and for each kernel
    log(p_reverse / p_forward). A kernel whose reverse is not in the mixture (or has
    weight 0) could never be undone, so the chain would not be reversible: a config error."""
    if not moves:
        raise ConfigError("moves: the mixture is empty; add birth, death and exchange kernels")
    kinds = [getattr(m, "plugin_name", type(m).__name__.lower()) for m in moves]
    names = []
    for m, kind in zip(moves, kinds, strict=True):
        name = str(getattr(m, "key", kind))
        names.append(name if name not in names else f"{name}_{len(names)}")
    w = np.array([float(getattr(m, "weight", 1.0)) for m in moves], dtype=np.float64)
    if (w < 0).any() or w.sum() <= 0:
        raise ConfigError(f"moves: weights must be >= 0 with a positive sum, got {w.tolist()}")
    w = w / w.sum()
    log_mix = np.zeros(len(moves))
    for i, m in enumerate(moves):
        rev = getattr(m, "reverse", "") or kinds[i]
        if w[i] == 0 or rev == kinds[i]:
            continue  # a self-reverse kernel (exchange) is symmetric on its own
        p_rev = float(sum(w[j] for j in range(len(moves)) if kinds[j] == rev))
        if p_rev == 0:
            raise ConfigError(
                f"moves.{names[i]}: its reverse move {rev!r} must be in the mixture with a "
                f"positive weight (kernels: {', '.join(names)})"
            )
        # kernels of one kind (parameter-free birth/death) propose the same move together
        p_fwd = float(sum(w[j] for j in range(len(moves)) if kinds[j] == kinds[i]))
        log_mix[i] = math.log(p_rev) - math.log(p_fwd)
    return np.cumsum(w), log_mix, names


def pick(cum: np.ndarray, u: float) -> int:
    for j in range(len(cum)):
        if u < cum[j]:
            return j
    return len(cum) - 1


def step(
    rng: SplitMix64,
    ctx: EnergyContext,
    state: State,
    terms: list[EnergyTerm],
    moves: list[MoveKernel],
    cum: np.ndarray,
    log_mix: np.ndarray,
    temp: float,
    recompute: bool = False,
) -> tuple[int, bool, float]:
    """One proposal: pick a kernel, let it propose, price it, accept or not (state updated
    in place). Returns (kernel index, accepted, ΔE)."""
    j = pick(cum, rng.random())
    move = moves[j].propose(rng, ctx, state)
    if move is None:
        return j, False, 0.0
    u = rng.random()
    if recompute:
        after = State(ctx, state.after(move))
        d_e = sum(t.weight * (t.total(ctx, after) - t.total(ctx, state)) for t in terms)
    else:
        d_e = sum(t.weight * t.delta(ctx, state, move) for t in terms)
    log_a = -d_e / temp + move.log_q + log_mix[j]
    if log_a >= 0.0 or u < math.exp(log_a):
        state.apply(move, [] if recompute else terms, ctx)
        return j, True, float(d_e)
    return j, False, float(d_e)


def run_reference(
    ctx: EnergyContext,
    terms: list[EnergyTerm],
    moves: list[MoveKernel],
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: list[int],
    late_fraction: float = 0.1,
    recompute: bool = False,
) -> ChainResult:
    """The readable chain. ``recompute`` prices a proposal as total(S*) - total(S)."""
    cum, log_mix, names = mixture(moves)
    rng = SplitMix64(seed)
    state = State(ctx, start)
    energy = sum(t.weight * t.total(ctx, state) for t in terms)
    best, best_e = list(state.entries), energy
    proposed = dict.fromkeys(names, 0)
    accepted = dict.fromkeys(names, 0)
    trace = np.zeros(len(temperatures))
    late_from = int(math.floor(len(temperatures) * (1.0 - late_fraction)))
    late: dict[int, int] = {}
    t_start = time.perf_counter()
    for ti, temp in enumerate(temperatures):
        for _ in range(steps_per_temp):
            j, ok, d_e = step(rng, ctx, state, terms, moves, cum, log_mix, temp, recompute)
            proposed[names[j]] += 1
            if ok:
                accepted[names[j]] += 1
                energy += d_e
                if energy < best_e:
                    best, best_e = list(state.entries), energy
        trace[ti] = energy
        if ti >= late_from:
            for e in state.entries:
                late[e] = late.get(e, 0) + 1
    return ChainResult(
        best_entries=best,
        best_energy=best_e,
        final_entries=list(state.entries),
        trace=trace,
        proposed=proposed,
        accepted=accepted,
        seconds=time.perf_counter() - t_start,
        late_counts=late,
        n_late=len(temperatures) - late_from,
        backend="reference-recompute" if recompute else "reference",
    )


def fast_supported(terms: list[EnergyTerm], moves: list[MoveKernel]) -> bool:
    """True when every term and move class defines its own compiled twin (a subclass that
    only inherits ``fast_spec`` may have changed the maths, so it runs on the reference)."""
    if not all("fast_spec" in type(x).__dict__ for x in [*terms, *moves]):
        return False
    ious = {m.fast_spec()[1][2] for m in moves if m.fast_spec()[0] == 2}
    return len(ious) <= 1


def run_fast(
    ctx: EnergyContext,
    terms: list[EnergyTerm],
    moves: list[MoveKernel],
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: list[int],
    late_fraction: float = 0.1,
) -> ChainResult:
    """The same chain as :func:`run_reference`, in one compiled kernel."""
    if not fast_supported(terms, moves):
        raise ConfigError("optimizer.backend=fast: a term or move has no compiled twin")
    cum, log_mix, names = mixture(moves)
    n_t = len(terms)
    codes = np.zeros(n_t, dtype=np.int64)
    weights = np.array([float(t.weight) for t in terms])
    params = np.zeros((n_t, 4))
    tols: list[float] = []
    for i, t in enumerate(terms):
        code, par = t.fast_spec(ctx)
        codes[i] = code
        par = list(par)
        if code in (4, 5):  # modularity tree: first parameter tol -> index of its link matrix
            if par[0] not in tols:
                tols.append(par[0])
            par[0] = float(tols.index(par[0]))
        params[i, : len(par)] = par
    sims = (
        np.stack([ctx.similar(tol) for tol in tols])
        if tols
        else np.zeros((1, 1, 1), dtype=np.uint8)
    )
    m_codes = np.array([m.fast_spec()[0] for m in moves], dtype=np.int64)
    m_par = np.zeros((len(moves), 3))
    for i, m in enumerate(moves):
        par = m.fast_spec()[1]
        m_par[i, : len(par)] = par
    ious = {p[2] for p in m_par[m_codes == 2]} or {1.0}
    if len(ious) > 1:
        raise ConfigError("optimizer.backend=fast: exchange kernels must share local_iou")
    nb_ptr, nb_idx = ctx.neighbours(ious.pop())
    n_temps = len(temperatures)
    late_from = int(math.floor(n_temps * (1.0 - late_fraction)))
    trace = np.zeros(n_temps)
    best = np.zeros(ctx.max_elements, dtype=np.int64)
    final = np.zeros(ctx.max_elements, dtype=np.int64)
    late = np.zeros(ctx.n_entries, dtype=np.int64)
    proposed = np.zeros(len(moves), dtype=np.int64)
    accepted = np.zeros(len(moves), dtype=np.int64)
    out_k = np.zeros(2, dtype=np.int64)
    t0 = time.perf_counter()
    best_e = _chain(
        ctx.ratio, ctx.inter, ctx.areas, ctx.widths, ctx.heights, ctx.probs.reshape(-1),
        ctx.omega, sims, codes, weights, params, m_codes, cum, log_mix, m_par, nb_ptr, nb_idx,
        np.asarray(temperatures, dtype=np.float64), int(steps_per_temp),
        np.uint64(int(seed) & ((1 << 64) - 1)), np.asarray(start, dtype=np.int64),
        ctx.max_elements, late_from, trace, best, final, late, proposed, accepted, out_k,
    )  # fmt: skip
    seconds = time.perf_counter() - t0
    late_counts = {int(e): int(c) for e in np.flatnonzero(late) for c in [late[e]]}
    return ChainResult(
        best_entries=best[: out_k[0]].tolist(),
        best_energy=float(best_e),
        final_entries=final[: out_k[1]].tolist(),
        trace=trace,
        proposed={n: int(c) for n, c in zip(names, proposed, strict=True)},
        accepted={n: int(c) for n, c in zip(names, accepted, strict=True)},
        seconds=seconds,
        late_counts=late_counts,
        n_late=n_temps - late_from,
        backend="fast",
    )


# --- the compiled kernel ------------------------------------------------------------------
# One function so that numba compiles (and caches) once. It mirrors, expression for
# expression, the terms' ``next_cache``/``value`` and the kernels' ``propose`` in the same
# draw order; per-term running sums live in ``c0..c2``, the modularity tree in 64-bit link
# masks (``furniseg.core.modularity.clusters``). Term codes: 0 cover, 1 overlap,
# 2 weight, 3 state_size, 4 label_smoothing, 5 layout_variance; moves: 0 birth, 1 death,
# 2 exchange. The tree terms are priced last and only if the proposal could still be
# accepted given that they cannot fall below 0 (an exact early reject: same decisions).

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_ONE = np.uint64(1)


@njit(cache=True)
def _rand(st: np.ndarray) -> float:
    st[0] += _GOLDEN
    z = st[0]
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _randint(st: np.ndarray, n: int) -> int:
    return min(int(_rand(st) * n), n - 1)


@njit(cache=True)
def _row(mat, r, rects, k, skip, thr):  # noqa: ANN001, ANN202
    """Sum of mat[r, rects[j]] and count of those > thr over the slots j < k but skip."""
    acc = 0.0
    cnt = 0.0
    for j in range(k):
        if j != skip:
            v = mat[r, rects[j]]
            acc += v
            if v > thr:
                cnt += 1.0
    return acc, cnt


@njit(cache=True)
def _pair_change(mat, kind, slot, new_r, rects, k, thr):  # noqa: ANN001, ANN202
    """(Δ sum, Δ count) over pairs for a move, as ``furniseg.core.energy.pair_change``."""
    if kind == 0:
        return _row(mat, new_r, rects, k, -1, thr)
    old = rects[slot]
    if kind == 1:
        a, b = _row(mat, old, rects, k, slot, thr)
        return -a, -b
    if new_r == old:
        return 0.0, 0.0
    a1, b1 = _row(mat, new_r, rects, k, slot, thr)
    a0, b0 = _row(mat, old, rects, k, slot, thr)
    return a1 - a0, b1 - b0


@njit(cache=True)
def _term_value(code, par, c0, c1, c2, k, omega):  # noqa: ANN001, ANN202
    """A cheap term's value from its running sums (the terms' ``value``)."""
    if code == 0:
        return 1.0 - (c0 - par[0] * c1) / omega
    if code == 1:
        pairs = k * (k - 1) / 2
        soft = c1 / (par[0] * pairs) if pairs > 0 else 0.0
        return soft + par[2] * c2
    if code == 2:
        return c1 / k if k > 0 else 0.0
    if code == 3:
        return -k / par[0] + (par[1] if k == 1 else 0.0)
    return c0


@njit(cache=True)
def _tree_value(code, par, members, starts, m, rects, labs, widths, heights):  # noqa: ANN001, ANN202
    if code == 4:
        return label_disagreement_fast(members, starts, m, labs)
    return layout_spread_fast(members, starts, m, rects, widths, heights, par[1], par[2])


@njit(cache=True)
def _candidate_links(sim, adj, out, kind, slot, new_r, rects, k):  # noqa: ANN001, ANN202
    """Link masks of the state the move leads to (slots as ``State.after``)."""
    last = k - 1
    if kind == 0:
        m = np.uint64(0)
        for i in range(k):
            b = np.uint64(sim[new_r, rects[i]])
            out[i] = adj[i] | (b << np.uint64(k))
            m |= b << np.uint64(i)
        out[k] = m
    elif kind == 1:
        bi = _ONE << np.uint64(slot)
        bl = _ONE << np.uint64(last)
        for i in range(last):
            a = adj[last] if i == slot else adj[i]
            moved = (a & bl) != 0 and i != slot and slot != last
            a &= ~(bi | bl)
            if moved:
                a |= bi
            out[i] = a
    elif new_r == rects[slot]:
        for i in range(k):
            out[i] = adj[i]
    else:
        bi = _ONE << np.uint64(slot)
        m = np.uint64(0)
        for i in range(k):
            if i != slot:
                b = np.uint64(sim[new_r, rects[i]])
                out[i] = (adj[i] & ~bi) | (b << np.uint64(slot))
                m |= b << np.uint64(i)
        out[slot] = m


@njit(cache=True)
def _chain(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp,  # noqa: ANN001, ANN202, C901, PLR0912, PLR0915
           m_codes, cum, log_mix, m_par, nb_ptr, nb_idx, temps, steps, seed, start, max_k,
           late_from,
           trace, best, final, late, proposed, accepted, out_k):  # fmt: skip
    n = areas.shape[0]
    n_t = codes.shape[0]
    n_g = sims.shape[0]
    st = np.zeros(1, dtype=np.uint64)
    st[0] = seed
    cap = max_k + 2
    rects = np.zeros(cap, dtype=np.int64)
    labs = np.zeros(cap, dtype=np.int64)
    n_rects = np.zeros(cap, dtype=np.int64)
    n_labs = np.zeros(cap, dtype=np.int64)
    slot_of = np.full(n, -1, dtype=np.int64)
    adj = np.zeros((n_g, cap), dtype=np.uint64)
    n_adj = np.zeros((n_g, cap), dtype=np.uint64)
    members = np.zeros((n_g, cap), dtype=np.int64)
    starts = np.zeros((n_g, cap + 1), dtype=np.int64)
    n_m = np.zeros(n_g, dtype=np.int64)
    use_g = np.zeros(n_g, dtype=np.bool_)
    c = np.zeros((n_t, 3))
    nc = np.zeros((n_t, 3))
    vals = np.zeros(n_t)
    dts = np.zeros(n_t)
    k = start.shape[0]
    for i in range(k):
        rects[i] = start[i] // 3
        labs[i] = start[i] % 3
        slot_of[rects[i]] = i
    early_ok = True
    for t in range(n_t):
        if codes[t] >= 4:
            use_g[int(tp[t, 0])] = True
            early_ok = early_ok and tw[t] >= 0
    for g in range(n_g):
        if use_g[g]:
            sim = sims[g]
            for i in range(k):
                msk = np.uint64(0)
                for j in range(k):
                    if sim[rects[i], rects[j]]:
                        msk |= _ONE << np.uint64(j)
                adj[g, i] = msk
            n_m[g] = clusters(adj[g], k, members[g], starts[g])
    # fresh caches, as the terms' init_cache
    energy = 0.0
    for t in range(n_t):
        code = codes[t]
        if code == 0:
            for i in range(k):
                c[t, 0] += areas[rects[i]]
                if tp[t, 0] != 0.0:
                    c[t, 1] += _row(inter, rects[i], rects, i, -1, 0.0)[0]
        elif code == 1:
            for i in range(k):
                a, b = _row(ratio, rects[i], rects, i, -1, tp[t, 1])
                c[t, 1] += a
                c[t, 2] += b
        elif code == 2:
            for i in range(k):
                c[t, 1] += 1.0 - probs[rects[i] * 3 + labs[i]]
        elif code >= 4:
            g = int(tp[t, 0])
            c[t, 0] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], rects, labs,
                                  widths, heights)  # fmt: skip
        vals[t] = _term_value(code, tp[t], c[t, 0], c[t, 1], c[t, 2], k, omega)
        energy += tw[t] * vals[t]
    best_e = energy
    best_k = k
    for i in range(k):
        best[i] = rects[i] * 3 + labs[i]
    n_moves = m_codes.shape[0]
    for ti in range(temps.shape[0]):
        temp = temps[ti]
        for _ in range(steps):
            # --- propose (draw order as the kernels' propose) ---
            u0 = _rand(st)
            j = n_moves - 1
            for q in range(n_moves):
                if u0 < cum[q]:
                    j = q
                    break
            proposed[j] += 1
            kind = m_codes[j]
            slot = -1
            new_r = -1
            new_l = -1
            log_q = 0.0
            if kind == 0:
                if k >= min(n, max_k):
                    continue
                while True:
                    new_r = _randint(st, n)
                    if slot_of[new_r] < 0:
                        break
                new_l = _randint(st, 3)
                log_q = np.log(3 * (n - k)) - np.log(k + 1)
            elif kind == 1:
                if k <= 1:
                    continue
                slot = _randint(st, k)
                log_q = np.log(k) - np.log(3 * (n - k + 1))
            else:
                slot = _randint(st, k)
                uu = _rand(st)
                if uu < m_par[j, 0]:
                    new_r = rects[slot]
                    new_l = (labs[slot] + 1 + _randint(st, 2)) % 3
                elif uu < m_par[j, 0] + m_par[j, 1]:
                    q = rects[slot]
                    n_q = nb_ptr[q + 1] - nb_ptr[q]
                    if n_q == 0:
                        continue
                    new_r = nb_idx[nb_ptr[q] + _randint(st, n_q)]
                    if slot_of[new_r] >= 0:
                        continue
                    new_l = _randint(st, 3)
                    log_q = np.log(n_q) - np.log(nb_ptr[new_r + 1] - nb_ptr[new_r])
                else:
                    if k >= n:
                        continue
                    while True:
                        new_r = _randint(st, n)
                        if slot_of[new_r] < 0:
                            break
                    new_l = _randint(st, 3)
            u = _rand(st)
            nk = k + 1 if kind == 0 else (k - 1 if kind == 1 else k)
            # --- cheap terms: exact deltas from running sums ---
            bound = 0.0
            for t in range(n_t):
                code = codes[t]
                if code >= 4:
                    bound -= tw[t] * vals[t]  # a tree term cannot fall below 0
                    continue
                a0, a1, a2 = c[t, 0], c[t, 1], c[t, 2]
                if code == 0:
                    if kind != 0:
                        a0 -= areas[rects[slot]]
                    if kind != 1:
                        a0 += areas[new_r]
                    if tp[t, 0] != 0.0:
                        a1 += _pair_change(inter, kind, slot, new_r, rects, k, 0.0)[0]
                elif code == 1:
                    da, db = _pair_change(ratio, kind, slot, new_r, rects, k, tp[t, 1])
                    a1 += da
                    a2 += db
                elif code == 2:
                    if kind != 0:
                        a1 -= 1.0 - probs[rects[slot] * 3 + labs[slot]]
                    if kind != 1:
                        a1 += 1.0 - probs[new_r * 3 + new_l]
                nc[t, 0], nc[t, 1], nc[t, 2] = a0, a1, a2
                dts[t] = _term_value(code, tp[t], a0, a1, a2, nk, omega) - vals[t]
                bound += tw[t] * dts[t]
            if early_ok:
                la_max = -bound / temp + log_q + log_mix[j]
                if la_max < 0.0 and u >= np.exp(la_max):
                    continue
            # --- tree terms on the candidate state ---
            for g in range(n_g):
                if use_g[g]:
                    _candidate_links(sims[g], adj[g], n_adj[g], kind, slot, new_r, rects, k)
            if n_t > 0 and (use_g.any()):
                for i in range(k):
                    n_rects[i] = rects[i]
                    n_labs[i] = labs[i]
                if kind == 0:
                    n_rects[k] = new_r
                    n_labs[k] = new_l
                elif kind == 1:
                    n_rects[slot] = rects[k - 1]
                    n_labs[slot] = labs[k - 1]
                else:
                    n_rects[slot] = new_r
                    n_labs[slot] = new_l
                for g in range(n_g):
                    if use_g[g]:
                        n_m[g] = clusters(n_adj[g], nk, members[g], starts[g])
            for t in range(n_t):
                code = codes[t]
                if code >= 4:
                    g = int(tp[t, 0])
                    nc[t, 0] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], n_rects,
                                           n_labs, widths, heights)  # fmt: skip
                    dts[t] = nc[t, 0] - vals[t]
            d_e = 0.0
            for t in range(n_t):
                d_e += tw[t] * dts[t]
            log_a = -d_e / temp + log_q + log_mix[j]
            if not (log_a >= 0.0 or u < np.exp(log_a)):
                continue
            # --- accept ---
            accepted[j] += 1
            for t in range(n_t):
                c[t, 0], c[t, 1], c[t, 2] = nc[t, 0], nc[t, 1], nc[t, 2]
                vals[t] = _term_value(codes[t], tp[t], nc[t, 0], nc[t, 1], nc[t, 2], nk, omega)
            for g in range(n_g):
                if use_g[g]:
                    for i in range(nk):
                        adj[g, i] = n_adj[g, i]
            if kind == 0:
                rects[k] = new_r
                labs[k] = new_l
                slot_of[new_r] = k
            elif kind == 1:
                slot_of[rects[slot]] = -1
                if slot != k - 1:
                    rects[slot] = rects[k - 1]
                    labs[slot] = labs[k - 1]
                    slot_of[rects[slot]] = slot
            else:
                slot_of[rects[slot]] = -1
                rects[slot] = new_r
                labs[slot] = new_l
                slot_of[new_r] = slot
            k = nk
            energy += d_e
            if energy < best_e:
                best_e = energy
                best_k = k
                for i in range(k):
                    best[i] = rects[i] * 3 + labs[i]
        trace[ti] = energy
        if ti >= late_from:
            for i in range(k):
                late[rects[i] * 3 + labs[i]] += 1
    for i in range(k):
        final[i] = rects[i] * 3 + labs[i]
    out_k[0] = best_k
    out_k[1] = k
    return best_e
