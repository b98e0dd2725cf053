"""The rjMCMC loop with simulated annealing (paper §3.2.1, Eq. 12-19).

Acceptance (Metropolis-Hastings-Green, target tempered as π^(1/T), proposal ratio not):

    log a = -ΔE / T + log q(S | S*) - log q(S* | S) + log p_reverse - log p_forward

where the kernel's ``Move.log_q`` is the middle part and the last part comes from the
mixture weights (p_D / p_B for a birth, p_B / p_D for a death, 1 for an exchange).

Two paths run the same chain: :func:`run_reference` (readable Python over the term and
move objects; ``recompute=True`` prices each proposal by two full ``total`` evaluations,
the baseline of the benchmark) and :func:`run_fast` (one compiled kernel
that ``furniseg.core.kernel`` composes from the terms' and moves' compiled pieces).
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

from furniseg.core import kernel
from furniseg.core.energy import EnergyContext, EnergyTerm, MoveKernel, SplitMix64, State
from furniseg.core.errors import ConfigError
from furniseg.core.kernel import CompiledTerm

__all__ = [
    "Annealing",
    "ChainResult",
    "Schedule",
    "fast_supported",
    "mixture",
    "pack_terms",
    "pick",
    "run_fast",
    "run_reference",
    "step",
]


@dataclass
class Schedule:
    """Geometric cooling: T_i = T0 α^i while T_i ≥ T_min, ``steps_per_temp`` proposals each.

    ``patience`` > 0 is the standard frozen stop of annealing: a chain ends once its best
    energy has not fallen for that many consecutive temperatures (0 = run them all)."""

    T0: float
    T_min: float
    alpha: float
    steps_per_temp: int
    patience: int = 0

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
        """Proposals of the whole schedule (an upper bound when ``patience`` is on)."""
        return len(self.temperatures()) * int(self.steps_per_temp)


class Annealing:
    """The schedule of an optimizer that anneals (``rjmcmc``, ``pohlen``): both read it from
    the same attributes, so that their speed comparison runs like for like."""

    T0: float
    T_min: float
    alpha: float
    steps_per_temp: int
    patience: int

    def schedule(self) -> Schedule:
        return Schedule(
            self.T0, self.T_min, self.alpha, int(self.steps_per_temp), int(self.patience)
        )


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
    temps_run: int = -1  # temperatures actually run (< len(trace) after a frozen stop)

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
            "temperatures_run": self.temps_run if self.temps_run >= 0 else len(self.trace),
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
    patience: int = 0,
) -> ChainResult:
    """The readable chain. ``recompute`` prices a proposal as total(S*) - total(S).
    ``patience``: the frozen stop of :class:`Schedule`; the temperatures it skips keep the
    frozen state (trace and late counts as if it had stayed put)."""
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
    n_temps, ti, still, temps_run = len(temperatures), 0, 0, 0
    while ti < n_temps:
        best_before = best_e
        for _ in range(steps_per_temp):
            j, ok, d_e = step(
                rng, ctx, state, terms, moves, cum, log_mix, temperatures[ti], recompute
            )
            proposed[names[j]] += 1
            if ok:
                accepted[names[j]] += 1
                energy += d_e
                if energy < best_e:
                    best, best_e = list(state.entries), energy
        still = still + 1 if best_e >= best_before else 0
        last = n_temps if 0 < patience <= still else ti + 1
        temps_run = ti + 1
        for tj in range(ti, last):
            trace[tj] = energy
            if tj >= late_from:
                for e in state.entries:
                    late[e] = late.get(e, 0) + 1
        ti = last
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
        temps_run=temps_run,
    )


def fast_supported(terms: list[EnergyTerm], moves: list[MoveKernel]) -> bool:
    """True when every term and move class defines its own compiled twin (a subclass that
    only inherits ``fast_spec`` may have changed the maths, so it runs on the reference)
    and the moves that read neighbour lists agree on their IoU."""
    if not all("fast_spec" in type(x).__dict__ for x in [*terms, *moves]):
        return False
    return len(_neighbour_ious(moves)) <= 1


def _neighbour_ious(moves: list[MoveKernel]) -> set[float]:
    specs = [m.fast_spec() for m in moves]
    return {float(par[piece.neighbours]) for piece, par in specs if piece.neighbours >= 0}


def pack_terms(
    ctx: EnergyContext, terms: list[EnergyTerm]
) -> tuple[list[CompiledTerm], np.ndarray, np.ndarray, np.ndarray]:
    """The terms' compiled pieces, weights, parameters and modularity link matrices for the
    compiled kernel (``furniseg.core.kernel``)."""
    n_t = len(terms)
    pieces: list[CompiledTerm] = []
    weights = np.array([float(t.weight) for t in terms])
    params = np.zeros((n_t, 4))
    tols: list[float] = []
    for i, t in enumerate(terms):
        piece, par = t.fast_spec(ctx)
        pieces.append(piece)
        par = list(par)
        if len(par) > params.shape[1]:
            raise ConfigError(f"energy term {i}: a compiled piece reads at most 4 parameters")
        if piece.tree:  # modularity tree: first parameter tol -> index of its link matrix
            if par[0] not in tols:
                tols.append(par[0])
            par[0] = float(tols.index(par[0]))
        params[i, : len(par)] = par
    sims = (
        np.stack([ctx.similar(tol) for tol in tols])
        if tols
        else np.zeros((1, 1, 1), dtype=np.uint8)
    )
    return pieces, weights, params, sims


def kernel_tables(ctx: EnergyContext, sims: np.ndarray) -> tuple:
    """The per-image tables of the compiled kernel, in the order of its functions'
    arguments (``kernel.TABLES`` and the link matrices)."""
    return (ctx.ratio, ctx.inter, ctx.areas, ctx.widths, ctx.heights, ctx.probs.reshape(-1),
            float(ctx.omega), sims)  # fmt: skip


def run_fast(
    ctx: EnergyContext,
    terms: list[EnergyTerm],
    moves: list[MoveKernel],
    temperatures: np.ndarray,
    steps_per_temp: int,
    seed: int,
    start: list[int],
    late_fraction: float = 0.1,
    patience: int = 0,
    max_k: int | None = None,
    labels_of: np.ndarray | None = None,
) -> ChainResult:
    """The same chain as :func:`run_reference`, in one compiled kernel composed from the
    terms' and moves' compiled pieces. ``max_k``: at most this many elements (default
    ``ctx.max_elements``); ``labels_of``: a fixed label per rectangle, for moves that do
    not sample labels."""
    if not fast_supported(terms, moves):
        raise ConfigError(
            "optimizer.backend=fast: a term or move has no compiled twin, or the moves' "
            "neighbour IoUs differ"
        )
    cum, log_mix, names = mixture(moves)
    pieces, weights, params, sims = pack_terms(ctx, terms)
    specs = [m.fast_spec() for m in moves]
    chain = kernel.compose(pieces, [piece for piece, _ in specs]).chain
    m_par = np.zeros((len(moves), 4))
    for i, (_, par) in enumerate(specs):
        m_par[i, : len(par)] = par
    nb_ptr, nb_idx = ctx.neighbours((_neighbour_ious(moves) or {1.0}).pop())
    max_k = ctx.max_elements if max_k is None else int(max_k)
    fixed = np.zeros(0, dtype=np.int64) if labels_of is None else labels_of
    n_temps = len(temperatures)
    late_from = int(math.floor(n_temps * (1.0 - late_fraction)))
    trace = np.zeros(n_temps)
    best = np.zeros(max_k, dtype=np.int64)
    final = np.zeros(max_k, dtype=np.int64)
    late = np.zeros(ctx.n_entries, dtype=np.int64)
    proposed = np.zeros(len(moves), dtype=np.int64)
    accepted = np.zeros(len(moves), dtype=np.int64)
    out_k = np.zeros(3, dtype=np.int64)
    t0 = time.perf_counter()
    best_e = chain(
        *kernel_tables(ctx, sims), weights, params, cum, log_mix, m_par, nb_ptr, nb_idx,
        np.asarray(fixed, dtype=np.int64), np.asarray(temperatures, dtype=np.float64),
        int(steps_per_temp), np.uint64(int(seed) & ((1 << 64) - 1)),
        np.asarray(start, dtype=np.int64), max_k, late_from, int(patience), trace, best,
        final, late, proposed, accepted, out_k,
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
        temps_run=int(out_k[2]),
    )
