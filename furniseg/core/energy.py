"""Selection energy (paper Eq. 5-11): per-image context, sampler state, term and move bases.

The sampler moves over *entries* of a :class:`~furniseg.core.types.WeightedPool`: entry ``e``
is rectangle ``e // 3`` with label ``e % 3``. A state holds at most one entry per rectangle
(two labels of the same rectangle would describe one physical element twice, so such a state
is outside the state space and no move ever proposes it; relabelling goes through
``exchange``). States also hold at least one element (Eq. 8 and Eq. 9-10 divide by K and M)
and at most ``max_elements`` (the fast path keeps the modularity tree in 64-bit masks).

Three separate pieces, as in blackjax: a :class:`MoveKernel` proposes a :class:`Move`
without looking at the energy, an :class:`EnergyTerm` prices it (``delta``), and the sampler
(``furniseg.core.sampler``) decides. Terms keep running sums in ``state.cache`` so that a
delta costs O(K) or less; ``total`` always recomputes from scratch and is the reference the
tests compare ``delta`` with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from furniseg.core.types import N_LABELS, WeightedPool

MASK64 = (1 << 64) - 1


class SplitMix64:
    """Tiny seeded generator shared bit-for-bit by the Python and the compiled sampler, so
    that the same seed gives the same chain on both paths (numba's own RNG stream differs
    from numpy's)."""

    def __init__(self, seed: int) -> None:
        self.state = int(seed) & MASK64

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def random(self) -> float:
        return (self.next_u64() >> 11) * (1.0 / 9007199254740992.0)

    def integers(self, n: int) -> int:
        """Uniform integer in [0, n)."""
        return min(int(self.random() * n), n - 1)


@dataclass
class EnergyContext:
    """What every term needs about one image, computed once per image.

    ``ratio[i, j] = |r_i ∩ r_j| / min(|r_i|, |r_j|)`` (Eq. 7) and ``inter[i, j] = |r_i ∩ r_j|``
    (Eq. 6) for every pair of pool rectangles, zero on the diagonal.
    """

    boxes: np.ndarray  # (N, 4)
    probs: np.ndarray  # (N, 3)
    front_size: tuple[int, int]  # (h, w)
    areas: np.ndarray  # (N,)
    widths: np.ndarray
    heights: np.ndarray
    inter: np.ndarray  # (N, N) float32 (sums are taken in float64)
    ratio: np.ndarray  # (N, N) float32
    omega: float  # front area Ω
    max_elements: int = 64
    _similar: dict[float, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_pool(cls, pool: WeightedPool, max_elements: int = 64) -> EnergyContext:
        boxes = np.ascontiguousarray(pool.boxes, dtype=np.float64).reshape(-1, 4)
        w = np.maximum(boxes[:, 2] - boxes[:, 0], 0.0)
        h = np.maximum(boxes[:, 3] - boxes[:, 1], 0.0)
        areas = w * h
        inter, ratio = _pair_tables(boxes, areas)
        fh, fw = pool.front_size
        return cls(
            boxes=boxes,
            probs=entry_weights(pool),
            front_size=(int(fh), int(fw)),
            areas=areas,
            widths=w,
            heights=h,
            inter=inter,
            ratio=ratio,
            omega=float(max(fh * fw, 1)),
            max_elements=int(max_elements),
        )

    @property
    def n_rects(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def n_entries(self) -> int:
        return self.n_rects * N_LABELS

    def weight(self, entry: int) -> float:
        """p(l | r, I) of an entry (Eq. 8)."""
        return float(self.probs[entry // N_LABELS, entry % N_LABELS])

    def neighbours(self, min_iou: float) -> tuple[np.ndarray, np.ndarray]:
        """Rectangles with IoU >= ``min_iou`` to each rectangle (itself excluded), as CSR
        ``(ptr, idx)``: the neighbours of r are ``idx[ptr[r]:ptr[r + 1]]``. Symmetric."""
        key = -float(min_iou) - 1.0  # shares the cache dict with ``similar`` (tol >= 0)
        if key not in self._similar:
            self._similar[key] = _neighbour_lists(self.inter, self.areas, float(min_iou))
        return self._similar[key]

    def similar(self, tol: float) -> np.ndarray:
        """(N, N) uint8: 1 where two rectangles have the same width and height within
        ``tol`` px -- the link of the modularity tree (``furniseg.core.modularity``)."""
        key = float(tol)
        if key not in self._similar:
            self._similar[key] = _similar_shapes(self.widths, self.heights, key)
        return self._similar[key]


# Per-image tables in one compiled pass each: the numpy broadcast version allocated a dozen
# N x N temporaries and cost ~0.2 s at N = 1,750 proposals.


@njit(cache=True)
def _pair_tables(boxes: np.ndarray, areas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = boxes.shape[0]
    inter = np.zeros((n, n), dtype=np.float32)  # float32: half the memory of 3,000+ pools
    ratio = np.zeros((n, n), dtype=np.float32)
    for i in range(n):
        for j in range(i + 1, n):
            ix = min(boxes[i, 2], boxes[j, 2]) - max(boxes[i, 0], boxes[j, 0])
            iy = min(boxes[i, 3], boxes[j, 3]) - max(boxes[i, 1], boxes[j, 1])
            if ix > 0 and iy > 0:
                a = ix * iy
                inter[i, j] = a
                inter[j, i] = a
                smaller = min(areas[i], areas[j])
                if smaller > 0:
                    ratio[i, j] = a / smaller
                    ratio[j, i] = a / smaller
    return inter, ratio


@njit(cache=True)
def _neighbour_lists(inter: np.ndarray, areas: np.ndarray, min_iou: float):  # noqa: ANN202
    n = inter.shape[0]
    ptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        for j in range(n):
            union = areas[i] + areas[j] - inter[i, j]
            if j != i and union > 0 and inter[i, j] / union >= min_iou:
                ptr[i + 1] += 1
    for i in range(n):
        ptr[i + 1] += ptr[i]
    idx = np.zeros(ptr[n], dtype=np.int64)
    for i in range(n):
        q = ptr[i]
        for j in range(n):
            union = areas[i] + areas[j] - inter[i, j]
            if j != i and union > 0 and inter[i, j] / union >= min_iou:
                idx[q] = j
                q += 1
    return ptr, idx


@njit(cache=True)
def _similar_shapes(widths: np.ndarray, heights: np.ndarray, tol: float) -> np.ndarray:
    n = widths.shape[0]
    sim = np.zeros((n, n), dtype=np.uint8)
    for i in range(n):
        for j in range(n):
            if i != j and abs(widths[i] - widths[j]) <= tol and abs(heights[i] - heights[j]) <= tol:
                sim[i, j] = 1
    return sim


@dataclass
class Move:
    """A proposed change. ``kind`` is ``birth`` (append entry ``add``), ``death`` (remove
    the element in ``slot``; the last slot moves into its place) or ``exchange`` (put
    ``add`` into ``slot``). ``log_q`` is log q(S|S*) - log q(S*|S) of the kernel itself;
    the sampler adds the mixture's log(p_reverse / p_forward)."""

    kind: str
    slot: int = -1
    add: int = -1
    log_q: float = 0.0
    reverse: str = ""


class State:
    """Entries in slot order, which rectangle sits in which slot, and the terms' caches."""

    def __init__(self, ctx: EnergyContext, entries: list[int] | np.ndarray) -> None:
        self.entries: list[int] = [int(e) for e in entries]
        self.slot_of_rect = np.full(ctx.n_rects, -1, dtype=np.int64)
        for s, e in enumerate(self.entries):
            r = e // N_LABELS
            if self.slot_of_rect[r] >= 0:
                raise ValueError(f"state holds rectangle {r} twice")
            self.slot_of_rect[r] = s
        self.cache: dict[str, Any] = {}

    @property
    def k(self) -> int:
        return len(self.entries)

    def rects(self) -> np.ndarray:
        return np.asarray(self.entries, dtype=np.int64) // N_LABELS

    def labels(self) -> np.ndarray:
        return np.asarray(self.entries, dtype=np.int64) % N_LABELS

    def has_rect(self, r: int) -> bool:
        return bool(self.slot_of_rect[r] >= 0)

    def after(self, move: Move) -> list[int]:
        """The entries of the state the move leads to (same slot order as ``apply``)."""
        out = list(self.entries)
        if move.kind == "birth":
            out.append(move.add)
        elif move.kind == "death":
            out[move.slot] = out[-1]
            out.pop()
        else:
            out[move.slot] = move.add
        return out

    def apply(self, move: Move, terms: list[EnergyTerm], ctx: EnergyContext) -> None:
        """Accept ``move``: terms update their caches first (they see the old state)."""
        for term in terms:
            term.commit(ctx, self, move)
        if move.kind == "birth":
            self.slot_of_rect[move.add // N_LABELS] = len(self.entries)
            self.entries.append(move.add)
        elif move.kind == "death":
            gone = self.entries[move.slot]
            last = self.entries.pop()
            self.slot_of_rect[gone // N_LABELS] = -1
            if move.slot < len(self.entries):
                self.entries[move.slot] = last
                self.slot_of_rect[last // N_LABELS] = move.slot
        else:
            old = self.entries[move.slot]
            self.slot_of_rect[old // N_LABELS] = -1
            self.entries[move.slot] = move.add
            self.slot_of_rect[move.add // N_LABELS] = move.slot

    def copy(self, ctx: EnergyContext) -> State:
        return State(ctx, self.entries)


class EnergyTerm:
    """One term of Eq. 5. ``weight`` is set by the pipeline from the preset (default 1).

    Subclasses implement ``total`` and, for speed, ``init_cache``/``delta_cached``/
    ``next_cache``: the cache is a small tuple of running sums stored under ``self.cache_key`` in
    ``state.cache``. The default delta is the difference of totals (always exact, slow).
    ``fast_spec`` returns ``(CompiledTerm, params)``, the term's compiled twin and the
    parameters it reads (``furniseg.core.kernel``); a term without one does not define it
    and runs on the reference path.
    """

    weight: float = 1.0

    @property
    def cache_key(self) -> str:
        params = sorted((k, v) for k, v in vars(self).items() if k not in ("weight", "key"))
        return f"{type(self).__name__}{params}"

    def total(self, ctx: EnergyContext, state: State) -> float:
        raise NotImplementedError

    def init_cache(self, ctx: EnergyContext, state: State) -> Any:
        return self.total(ctx, state)

    def next_cache(self, ctx: EnergyContext, state: State, move: Move) -> Any:
        return self.total(ctx, State(ctx, state.after(move)))

    def value(self, ctx: EnergyContext, cache: Any) -> float:
        return float(cache)

    def _cache(self, ctx: EnergyContext, state: State) -> Any:
        if self.cache_key not in state.cache:
            state.cache[self.cache_key] = self.init_cache(ctx, state)
        return state.cache[self.cache_key]

    def delta(self, ctx: EnergyContext, state: State, move: Move) -> float:
        """E(S*) - E(S) for the state S* that ``move`` leads to (unweighted)."""
        old = self.value(ctx, self._cache(ctx, state))
        return self.value(ctx, self.next_cache(ctx, state, move)) - old

    def commit(self, ctx: EnergyContext, state: State, move: Move) -> None:
        state.cache[self.cache_key] = self.next_cache(ctx, state, move)
        self._cache(ctx, state)

    def fast_spec(self, ctx: EnergyContext) -> tuple[Any, tuple[float, ...]] | None:
        return None


class MoveKernel:
    """One kernel of the move mixture; ``weight`` (mixture probability) is set by the
    pipeline. ``propose`` draws from ``rng`` and never evaluates the energy; it returns
    None when the move is impossible from this state (the proposal is then rejected)."""

    weight: float = 1.0
    reverse: str = ""

    def propose(self, rng: SplitMix64, ctx: EnergyContext, state: State) -> Move | None:
        raise NotImplementedError

    def fast_spec(self) -> tuple[Any, tuple[float, ...]] | None:
        """``(CompiledMove, params)``: the kernel's compiled twin (``furniseg.core.kernel``)."""
        return None


def draw_free_rect(rng: SplitMix64, ctx: EnergyContext, state: State) -> int:
    """A rectangle not in the state, uniformly (rejection; the caller ensures one exists)."""
    while True:
        r = rng.integers(ctx.n_rects)
        if state.slot_of_rect[r] < 0:
            return r


def total_energy(ctx: EnergyContext, state: State, terms: list[EnergyTerm]) -> float:
    return float(sum(t.weight * t.total(ctx, state) for t in terms))


def entry_weights(pool: WeightedPool) -> np.ndarray:
    """(N, 3) weights the energy reads (Eq. 8): p(l | r, I), times the rectangle's
    objectness when the weighting provides one. p(l | r, I) is normalised over the labels,
    so a fragment of a door is as confidently "door" as the door itself; objectness is the
    one factor that says whether r is a whole element at all. Reference and compiled paths
    both read ``ctx.probs``, so scaling here keeps them in agreement."""
    probs = np.asarray(pool.probs, dtype=np.float64).reshape(-1, N_LABELS)
    obj = getattr(pool, "objectness", None)
    if obj is None:
        return probs
    obj = np.clip(np.asarray(obj, dtype=np.float64).reshape(-1), 0.0, 1.0)
    return probs * obj[:, None]


def best_entry(pool: WeightedPool) -> int:
    """The single best-weighted entry: the start state of the chain."""
    return int(np.argmax(entry_weights(pool).reshape(-1)))


def pair_change(
    ctx: EnergyContext, state: State, move: Move, mat: np.ndarray, above: float | None = None
) -> float:
    """Change of ``sum over pairs {i, j} in the state of f(mat[i, j])`` caused by ``move``,
    with f the identity or, given ``above``, the indicator ``mat > above`` -- O(K)."""
    rects = state.rects()

    def row(r: int, skip: int) -> float:
        vals = mat[r, rects]
        if skip >= 0:
            vals = np.delete(vals, skip)
        return (
            float((vals > above).sum()) if above is not None else float(vals.sum(dtype=np.float64))
        )

    if move.kind == "birth":
        return row(move.add // N_LABELS, -1)
    old = int(rects[move.slot])
    if move.kind == "death":
        return -row(old, move.slot)
    new = move.add // N_LABELS
    if new == old:
        return 0.0
    return row(new, move.slot) - row(old, move.slot)


def pair_sum(
    ctx: EnergyContext, state: State, mat: np.ndarray, above: float | None = None
) -> float:
    """``sum over pairs {i, j} in the state of f(mat[i, j])`` from scratch."""
    rects = state.rects()
    sub = mat[np.ix_(rects, rects)]
    iu = np.triu_indices(len(rects), 1)
    vals = sub[iu]
    return float((vals > above).sum()) if above is not None else float(vals.sum(dtype=np.float64))


def random_pool(
    n: int, seed: int = 0, front_size: tuple[int, int] = (350, 500), min_side: float = 32.0
) -> WeightedPool:
    """A synthetic pool for tests and benchmarks: ``n`` random rectangles inside the front,
    label distributions from a flat Dirichlet."""
    rng = np.random.default_rng(seed)
    fh, fw = front_size
    x0 = rng.uniform(0, fw - min_side, n)
    y0 = rng.uniform(0, fh - min_side, n)
    x1 = np.minimum(x0 + rng.uniform(min_side, fw / 2, n), fw)
    y1 = np.minimum(y0 + rng.uniform(min_side, fh / 2, n), fh)
    boxes = np.stack([x0, y0, x1, y1], axis=1)
    return WeightedPool(
        boxes=boxes, probs=rng.dirichlet(np.ones(N_LABELS), n), front_size=front_size
    )


def grid_pool(
    n_spurious: int = 3,
    seed: int = 0,
    cols: int = 2,
    row_heights: tuple[float, ...] = (0.5, 0.25, 0.25),
    front_size: tuple[int, int] = (350, 500),
    min_side: float = 32.0,
) -> tuple[WeightedPool, np.ndarray]:
    """A pool as line pairs make it: every rectangle between two horizontal and two
    vertical lines (sides >= ``min_side``), the lines being a true grid -- ``cols``
    columns, rows of the given height shares, doors in the first row, drawers below --
    plus ``n_spurious`` random lines (handles, texture). True cells weigh 0.8 on their
    label, every other rectangle gets flat Dirichlet weights. Returns the pool and the
    sorted true entries."""
    rng = np.random.default_rng(seed)
    fh, fw = front_size
    xs = np.linspace(0, fw, cols + 1)
    ys = np.concatenate([[0.0], np.cumsum(row_heights) * fh])
    n_h = int(rng.integers(0, n_spurious + 1))
    hs = np.unique(np.concatenate([ys, rng.uniform(0, fh, n_h)]))
    vs = np.unique(np.concatenate([xs, rng.uniform(0, fw, n_spurious - n_h)]))
    boxes = np.array(
        [
            [x0, y0, x1, y1]
            for i, y0 in enumerate(hs)
            for y1 in hs[i + 1 :]
            for j, x0 in enumerate(vs)
            for x1 in vs[j + 1 :]
            if x1 - x0 >= min_side and y1 - y0 >= min_side
        ]
    )
    probs = rng.dirichlet(np.ones(N_LABELS), len(boxes))
    truth = []
    for r in range(len(row_heights)):
        for c in range(cols):
            cell = np.array([xs[c], ys[r], xs[c + 1], ys[r + 1]])
            i = int(np.flatnonzero(np.abs(boxes - cell).sum(axis=1) < 1e-9)[0])
            label = 0 if r == 0 else 1
            probs[i] = 0.1
            probs[i, label] = 0.8
            truth.append(i * N_LABELS + label)
    pool = WeightedPool(boxes=boxes, probs=probs, front_size=front_size)
    return pool, np.sort(np.asarray(truth))
