"""The compiled rjMCMC kernel behind :func:`furniseg.core.sampler.run_fast` (paper §3.2.1,
Eq. 12-19).

Kept apart from the readable chain in ``sampler.py`` so that both stay short. The caches
and the pricing of a move are public: the baseline's fixed-K chain (``pohlen_chain.py``)
is built from the same functions.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from furniseg.core.modularity import clusters, label_disagreement_fast, layout_spread_fast

# --- the compiled kernel ------------------------------------------------------------------
# It mirrors, expression for expression, the terms' ``next_cache``/``value`` and the
# kernels' ``propose`` in the same draw order; per-term running sums live in ``c0..c2``, the
# modularity tree in 64-bit link masks (``furniseg.core.modularity.clusters``). Term codes:
# 0 cover, 1 overlap, 2 weight, 3 state_size, 4 label_smoothing, 5 layout_variance; moves:
# 0 birth, 1 death, 2 exchange. The state's caches and the pricing of a move are public
# (:func:`new_work`, :func:`init_caches`, :func:`price_move`, :func:`accept_move`): the
# rjMCMC chain here and the baseline's fixed-K chain (``pohlen_chain``) share them.

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_ONE = np.uint64(1)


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
        if par[0] > 0.5:  # summed form: sum_k (offset - w_k) = c1 - (1 - offset) k
            return c1 - (1.0 - par[1]) * k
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


# The per-proposal pieces run without reference counting (``_nrt=False``; they allocate
# nothing): as ordinary calls their ~30 array arguments cost a reference-count update each
# on every proposal, which doubled the chains' time (inlining them kept those updates).
# Argument order: the per-image tables (``sampler.kernel_tables``), the terms
# (codes, weights, params as ``sampler.pack_terms``), then the scratch of :func:`new_work`.


@njit(cache=True)
def init_caches(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp,  # noqa: ANN001, ANN201
                rects, labs, k, cs, adj, members, starts, n_m, use_g):  # fmt: skip
    """Fresh caches of the state in the first k slots (the terms' ``init_cache``).

    Returns (energy, early_ok); early_ok: every tree term has a weight >= 0, so the exact
    early reject of :func:`price_move` is valid."""
    n_t = codes.shape[0]
    early_ok = True
    for t in range(n_t):
        if codes[t] >= 4:
            use_g[int(tp[t, 0])] = True
            early_ok = early_ok and tw[t] >= 0
    for g in range(sims.shape[0]):
        if use_g[g]:
            sim = sims[g]
            for i in range(k):
                msk = np.uint64(0)
                for j in range(k):
                    if sim[rects[i], rects[j]]:
                        msk |= _ONE << np.uint64(j)
                adj[g, i] = msk
            n_m[g] = clusters(adj[g], k, members[g], starts[g])
    energy = 0.0
    for t in range(n_t):
        code = codes[t]
        cs[t, :] = 0.0
        if code == 0:
            for i in range(k):
                cs[t, 0] += areas[rects[i]]
                if tp[t, 0] != 0.0:
                    cs[t, 1] += _row(inter, rects[i], rects, i, -1, 0.0)[0]
        elif code == 1:
            for i in range(k):
                a, b = _row(ratio, rects[i], rects, i, -1, tp[t, 1])
                cs[t, 1] += a
                cs[t, 2] += b
        elif code == 2:
            for i in range(k):
                cs[t, 1] += 1.0 - probs[rects[i] * 3 + labs[i]]
        elif code >= 4:
            g = int(tp[t, 0])
            cs[t, 0] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], rects, labs,
                                  widths, heights)  # fmt: skip
        cs[t, 6] = _term_value(code, tp[t], cs[t, 0], cs[t, 1], cs[t, 2], k, omega)
        energy += tw[t] * cs[t, 6]
    return energy, early_ok


@njit(cache=True, _nrt=False)
def price_move(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp,  # noqa: ANN001, ANN201, C901, PLR0912, PLR0913
               rects, labs, k, kind, slot, new_r, new_l, cand, cs, adj, n_adj, members, starts,
               n_m, use_g, early_ok, log_extra, temp, u):  # fmt: skip
    """ΔE of a move (the energy after it minus the energy now), leaving the candidate's
    caches in ``cs``/``cand`` for :func:`accept_move`; +inf when the move is rejected early.

    Cheap terms first, from their running sums; the tree terms are priced last and only if
    the move could still pass ``u < exp(-ΔE/T + log_extra)`` given that they cannot fall
    below 0 (an exact early reject: the same decisions as pricing everything)."""
    n_t = codes.shape[0]
    nk = k + 1 if kind == 0 else (k - 1 if kind == 1 else k)
    bound = 0.0
    for t in range(n_t):
        code = codes[t]
        if code >= 4:
            bound -= tw[t] * cs[t, 6]  # a tree term cannot fall below 0
            continue
        a0, a1, a2 = cs[t, 0], cs[t, 1], cs[t, 2]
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
        cs[t, 3], cs[t, 4], cs[t, 5] = a0, a1, a2
        cs[t, 7] = _term_value(code, tp[t], a0, a1, a2, nk, omega) - cs[t, 6]
        bound += tw[t] * cs[t, 7]
    if early_ok:
        la_max = -bound / temp + log_extra
        if la_max < 0.0 and u >= np.exp(la_max):
            return np.inf
    n_g = sims.shape[0]
    if use_g.any():
        for g in range(n_g):
            if use_g[g]:
                _candidate_links(sims[g], adj[g], n_adj[g], kind, slot, new_r, rects, k)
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
        for g in range(n_g):
            if use_g[g]:
                n_m[g] = clusters(n_adj[g], nk, members[g], starts[g])
    d_e = 0.0
    for t in range(n_t):
        code = codes[t]
        if code >= 4:
            g = int(tp[t, 0])
            cs[t, 3] = _tree_value(code, tp[t], members[g], starts[g], n_m[g], cand[0], cand[1],
                                   widths, heights)  # fmt: skip
            cs[t, 7] = cs[t, 3] - cs[t, 6]
        d_e += tw[t] * cs[t, 7]
    return d_e


@njit(cache=True, _nrt=False)
def accept_move(omega, codes, tp, rects, labs, slot_of, cs, adj, n_adj, use_g,  # noqa: ANN001, ANN201
                k, kind, slot, new_r, new_l):  # fmt: skip
    """Apply the move last priced by :func:`price_move`: caches, link masks and slots (a
    death moves the last slot into the freed one, as ``State.after``). Returns the new k."""
    nk = k + 1 if kind == 0 else (k - 1 if kind == 1 else k)
    for t in range(codes.shape[0]):
        cs[t, 0], cs[t, 1], cs[t, 2] = cs[t, 3], cs[t, 4], cs[t, 5]
        cs[t, 6] = _term_value(codes[t], tp[t], cs[t, 3], cs[t, 4], cs[t, 5], nk, omega)
    for g in range(adj.shape[0]):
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
    return nk


@njit(cache=True)
def frozen_stop(still, improved, patience, ti, n_temps):  # noqa: ANN001, ANN201
    """(temperatures without a new best, index of the next temperature to run): the frozen
    stop of ``sampler.Schedule`` jumps to the end once ``patience`` (> 0) is reached."""
    still = 0 if improved else still + 1
    return still, (n_temps if 0 < patience <= still else ti + 1)


@njit(cache=True)
def _chain(ratio, inter, areas, widths, heights, probs, omega, sims, codes, tw, tp, m_codes, cum, log_mix, m_par, nb_ptr, nb_idx, temps, steps, seed,  # noqa: ANN001, ANN202, C901, PLR0912, PLR0915
           start, max_k, late_from, patience,
           trace, best, final, late, proposed, accepted, out_k):  # fmt: skip
    """The rjMCMC chain. ``patience`` > 0 stops once the best energy has not fallen for that
    many consecutive temperatures (the rest of the schedule is the frozen state: its trace
    and late counts are filled in). out_k = (best k, final k, temperatures run)."""
    n = areas.shape[0]
    st = np.zeros(1, dtype=np.uint64)
    st[0] = seed
    rects, labs, cand, slot_of, cs, adj, n_adj, members, starts, n_m, use_g = new_work(
        n, codes.shape[0], sims.shape[0], max_k + 2
    )
    k = start.shape[0]
    for i in range(k):
        rects[i] = start[i] // 3
        labs[i] = start[i] % 3
        slot_of[rects[i]] = i
    energy, early_ok = init_caches(ratio, inter, areas, widths, heights, probs, omega, sims,
                                   codes, tw, tp, rects, labs, k, cs, adj, members, starts,
                                   n_m, use_g)  # fmt: skip
    best_e = energy
    best_k = k
    for i in range(k):
        best[i] = rects[i] * 3 + labs[i]
    n_moves = m_codes.shape[0]
    n_temps = temps.shape[0]
    still = 0
    ti = 0
    while ti < n_temps:
        temp = temps[ti]
        best_before = best_e
        for _ in range(steps):
            # --- propose (draw order as the kernels' propose) ---
            u0 = rand(st)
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
                    new_r = randint(st, n)
                    if slot_of[new_r] < 0:
                        break
                new_l = randint(st, 3)
                log_q = np.log(3 * (n - k)) - np.log(k + 1)
            elif kind == 1:
                if k <= 1:
                    continue
                slot = randint(st, k)
                log_q = np.log(k) - np.log(3 * (n - k + 1))
            else:
                slot = randint(st, k)
                uu = rand(st)
                if uu < m_par[j, 0]:
                    new_r = rects[slot]
                    new_l = (labs[slot] + 1 + randint(st, 2)) % 3
                elif uu < m_par[j, 0] + m_par[j, 1]:
                    q = rects[slot]
                    n_q = nb_ptr[q + 1] - nb_ptr[q]
                    if n_q == 0:
                        continue
                    new_r = nb_idx[nb_ptr[q] + randint(st, n_q)]
                    if slot_of[new_r] >= 0:
                        continue
                    new_l = randint(st, 3)
                    log_q = np.log(n_q) - np.log(nb_ptr[new_r + 1] - nb_ptr[new_r])
                else:
                    if k >= n:
                        continue
                    while True:
                        new_r = randint(st, n)
                        if slot_of[new_r] < 0:
                            break
                    new_l = randint(st, 3)
            u = rand(st)
            extra = log_q + log_mix[j]
            d_e = price_move(ratio, inter, areas, widths, heights, probs, omega, sims, codes,
                             tw, tp, rects, labs, k, kind, slot, new_r, new_l, cand, cs, adj,
                             n_adj, members, starts, n_m, use_g, early_ok, extra, temp,
                             u)  # fmt: skip
            log_a = -d_e / temp + extra
            if not (log_a >= 0.0 or u < np.exp(log_a)):
                continue
            accepted[j] += 1
            k = accept_move(omega, codes, tp, rects, labs, slot_of, cs, adj, n_adj, use_g, k,
                            kind, slot, new_r, new_l)  # fmt: skip
            energy += d_e
            if energy < best_e:
                best_e = energy
                best_k = k
                for i in range(k):
                    best[i] = rects[i] * 3 + labs[i]
        still, last = frozen_stop(still, best_e < best_before, patience, ti, n_temps)
        if last == n_temps:
            out_k[2] = ti + 1
        for tj in range(ti, last):
            trace[tj] = energy
            if tj >= late_from:
                for i in range(k):
                    late[rects[i] * 3 + labs[i]] += 1
        ti = last
    for i in range(k):
        final[i] = rects[i] * 3 + labs[i]
    out_k[0] = best_k
    out_k[1] = k
    return best_e
