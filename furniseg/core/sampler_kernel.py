"""The compiled rjMCMC kernel behind :func:`furniseg.core.sampler.run_fast` (paper §3.2.1,
Eq. 12-19).

Kept apart from the readable chain in ``sampler.py`` so that both stay short; the names
are re-exported there (the baseline's fixed-K loop in ``pohlen_chain.py`` reuses them).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from furniseg.core.modularity import clusters, label_disagreement_fast, layout_spread_fast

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
