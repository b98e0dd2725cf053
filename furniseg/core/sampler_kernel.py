"""The building blocks of the compiled chain (paper §3.2.1, Eq. 12-19).

:func:`furniseg.core.kernel.compose` generates the chain from these blocks and the
configured terms' and moves' compiled pieces; the pieces use them too: the random draws
(:func:`rand`, :func:`randint`, the same SplitMix64 stream as ``energy.SplitMix64``),
sums over the state's pairs (:func:`row_sum`, :func:`pair_delta`), the scratch of a chain
(:func:`new_work`), the slot book-keeping of a move, and the modularity tree's link masks
(64-bit, ``furniseg.core.modularity.clusters``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
ONE = np.uint64(1)


@njit(cache=True)
def rand(st: np.ndarray) -> float:
    """One uniform in [0, 1) from the SplitMix64 state ``st[0]`` (as ``energy.SplitMix64``)."""
    st[0] += _GOLDEN
    z = st[0]
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def randint(st: np.ndarray, n: int) -> int:
    """A uniform integer in [0, n), from one :func:`rand` draw."""
    return min(int(rand(st) * n), n - 1)


@njit(cache=True)
def row_sum(mat, r, rects, k, skip, thr):  # noqa: ANN001, ANN202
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
def pair_delta(mat, kind, slot, new_r, rects, k, thr):  # noqa: ANN001, ANN202
    """(Δ sum, Δ count) over pairs for a move (kind 0 birth, 1 death, 2 exchange), as
    ``furniseg.core.energy.pair_change``."""
    if kind == 0:
        return row_sum(mat, new_r, rects, k, -1, thr)
    old = rects[slot]
    if kind == 1:
        a, b = row_sum(mat, old, rects, k, slot, thr)
        return -a, -b
    if new_r == old:
        return 0.0, 0.0
    a1, b1 = row_sum(mat, new_r, rects, k, slot, thr)
    a0, b0 = row_sum(mat, old, rects, k, slot, thr)
    return a1 - a0, b1 - b0


@njit(cache=True)
def candidate_links(sim, adj, out, kind, slot, new_r, rects, k):  # noqa: ANN001, ANN202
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
        bi = ONE << np.uint64(slot)
        bl = ONE << np.uint64(last)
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
        bi = ONE << np.uint64(slot)
        m = np.uint64(0)
        for i in range(k):
            if i != slot:
                b = np.uint64(sim[new_r, rects[i]])
                out[i] = (adj[i] & ~bi) | (b << np.uint64(slot))
                m |= b << np.uint64(i)
        out[slot] = m


@njit(cache=True)
def new_work(n, n_t, n_g, cap):  # noqa: ANN001, ANN201
    """Scratch of one chain: slots (rects, labs), the candidate state's (``cand``: rects,
    labs), slot_of; per term ``cs`` = its running sums (0-2), the candidate's (3-5), its
    value (6) and change (7); the link masks (now, candidate) and the leaf clusters of the
    modularity tree (one row per link matrix)."""
    return (
        np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.int64),
        np.zeros((2, cap), dtype=np.int64), np.full(n, -1, dtype=np.int64), np.zeros((n_t, 8)),
        np.zeros((n_g, cap), dtype=np.uint64), np.zeros((n_g, cap), dtype=np.uint64),
        np.zeros((n_g, cap), dtype=np.int64), np.zeros((n_g, cap + 1), dtype=np.int64),
        np.zeros(n_g, dtype=np.int64), np.zeros(n_g, dtype=np.bool_),
    )  # fmt: skip


@njit(cache=True)
def candidate_slots(cand, rects, labs, k, kind, slot, new_r, new_l):  # noqa: ANN001, ANN201
    """The candidate state's slots (``cand``: rects, labs), as ``State.after``."""
    for i in range(k):
        cand[0, i] = rects[i]
        cand[1, i] = labs[i]
    if kind == 0:
        cand[0, k] = new_r
        cand[1, k] = new_l
    elif kind == 1:
        cand[0, slot] = rects[k - 1]
        cand[1, slot] = labs[k - 1]
    else:
        cand[0, slot] = new_r
        cand[1, slot] = new_l


@njit(cache=True)
def apply_slots(rects, labs, slot_of, k, kind, slot, new_r, new_l):  # noqa: ANN001, ANN201
    """Apply a move to the slots: a death moves the last slot into the freed one (as
    ``State.apply``)."""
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


@njit(cache=True)
def draw_free(st, n, slot_of):  # noqa: ANN001, ANN201
    """A rectangle not in the state, uniformly, by rejection (the caller ensures one is
    free), as ``energy.draw_free_rect``."""
    while True:
        r = randint(st, n)
        if slot_of[r] < 0:
            return r


@njit(cache=True)
def frozen_stop(still, improved, patience, ti, n_temps):  # noqa: ANN001, ANN201
    """(temperatures without a new best, index of the next temperature to run): the frozen
    stop of ``sampler.Schedule`` jumps to the end once ``patience`` (> 0) is reached."""
    still = 0 if improved else still + 1
    return still, (n_temps if 0 < patience <= still else ti + 1)
