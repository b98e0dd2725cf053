"""The modularity tree Γ of a state (paper Fig. 2, used by Eq. 9 and Eq. 10).

Definition used here. Two selected rectangles are *siblings-linked* when their widths and
their heights both differ by at most ``tol`` pixels (release: 10 px in the 500-px front
frame). The *leaf clusters* are the connected components of that link over the state's
rectangles (single linkage: the clustering is closed recursively -- a rectangle joins a
cluster as soon as it matches any member). Γ is the root (the whole front) whose children
are the leaf clusters, whose children are the rectangles. The paper's intermediate nodes
("sharing height and/or width") group clusters but no term of Eq. 9-10 reads them: both
sum over the nodes whose children are leaves, so those are the only ones built.

Intent (paper): siblings of a branch tend to share a label (label smoothing, Eq. 9) and a
shape (layout variance, Eq. 10). ``M`` is the number of leaf clusters; a cluster of one
rectangle counts in M and contributes 0 to both sums.

Cost: the clustering depends only on the state's K rectangles (K <= 64), so it is rebuilt
for each proposal; the compiled sampler does it on 64-bit adjacency masks in O(K).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def leaf_clusters(widths: np.ndarray, heights: np.ndarray, tol: float) -> list[list[int]]:
    """Connected components (indices into the inputs, each sorted, ordered by their
    smallest index) of the link |Δw| <= tol and |Δh| <= tol."""
    k = len(widths)
    parent = list(range(k))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for i in range(k):
        for j in range(i + 1, k):
            if abs(widths[i] - widths[j]) <= tol and abs(heights[i] - heights[j]) <= tol:
                ri, rj = find(i), find(j)
                if ri != rj:
                    parent[max(ri, rj)] = min(ri, rj)
    groups: dict[int, list[int]] = {}
    for i in range(k):
        groups.setdefault(find(i), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def label_disagreement(clusters: list[list[int]], labels: np.ndarray) -> float:
    """E_ls (Eq. 9): (1/M) sum over clusters of the share of sibling pairs whose labels
    differ."""
    if not clusters:
        return 0.0
    total = 0.0
    for c in clusters:
        n = len(c)
        if n < 2:
            continue
        counts = np.bincount(labels[c], minlength=3)
        pairs = n * (n - 1) / 2
        same = float((counts * (counts - 1) / 2).sum())
        total += (pairs - same) / pairs
    return total / len(clusters)


def layout_spread(clusters: list[list[int]], widths: np.ndarray, heights: np.ndarray) -> float:
    """E_lv (Eq. 10): (1/M) sum over clusters of sum_children (h - h_m)^2 + (w - w_m)^2,
    in whatever unit ``widths``/``heights`` are given."""
    if not clusters:
        return 0.0
    total = 0.0
    for c in clusters:
        if len(c) < 2:
            continue
        w, h = widths[c], heights[c]
        total += float(((w - w.mean()) ** 2).sum() + ((h - h.mean()) ** 2).sum())
    return total / len(clusters)


# --- compiled twin (the tree terms' compiled twins, furniseg.core.kernel) ----------------
# A state of k <= 64 elements keeps, per slot, a 64-bit mask of the slots it is linked to.
# The clusters are found by a breadth-first walk over the masks, O(k + links); both tree
# terms then read the same cluster list.

ONE = np.uint64(1)
_DEBRUIJN = np.uint64(0x03F79D71B4CB0A89)
_DEBRUIJN_INDEX = np.zeros(64, dtype=np.int64)
for _i in range(64):
    _DEBRUIJN_INDEX[(((1 << _i) * 0x03F79D71B4CB0A89) & ((1 << 64) - 1)) >> 58] = _i


@njit(cache=True)
def clusters(adj: np.ndarray, k: int, members: np.ndarray, starts: np.ndarray) -> int:
    """Leaf clusters of the first ``k`` slots: cluster c is ``members[starts[c]:starts[c+1]]``,
    clusters ordered by their smallest slot (as :func:`leaf_clusters`). Returns M."""
    visited = np.uint64(0)
    m = 0
    tail = 0
    for s in range(k):
        if (visited >> np.uint64(s)) & ONE:
            continue
        starts[m] = tail
        m += 1
        visited |= ONE << np.uint64(s)
        members[tail] = s
        head = tail
        tail += 1
        while head < tail:
            nb = adj[members[head]] & ~visited
            head += 1
            visited |= nb
            while nb:
                low = nb & (~nb + ONE)
                members[tail] = _DEBRUIJN_INDEX[(low * _DEBRUIJN) >> np.uint64(58)]
                tail += 1
                nb ^= low
    starts[m] = tail
    return m


@njit(cache=True)
def label_disagreement_fast(members, starts, m, labels):  # noqa: ANN001, ANN201
    """E_ls of a cluster list (see :func:`label_disagreement`)."""
    total = 0.0
    for c in range(m):
        n = starts[c + 1] - starts[c]
        if n < 2:
            continue
        c0 = 0
        c1 = 0
        for q in range(starts[c], starts[c + 1]):
            lab = labels[members[q]]
            if lab == 0:
                c0 += 1
            elif lab == 1:
                c1 += 1
        c2 = n - c0 - c1
        pairs = n * (n - 1) / 2
        same = c0 * (c0 - 1) / 2 + c1 * (c1 - 1) / 2 + c2 * (c2 - 1) / 2
        total += (pairs - same) / pairs
    return total / m if m > 0 else 0.0


@njit(cache=True)
def layout_spread_fast(members, starts, m, rects, widths, heights, wunit, hunit):  # noqa: ANN001, ANN201
    """E_lv of a cluster list (see :func:`layout_spread`)."""
    total = 0.0
    for c in range(m):
        a, b = starts[c], starts[c + 1]
        n = b - a
        if n < 2:
            continue
        mw = 0.0
        mh = 0.0
        for q in range(a, b):
            mw += widths[rects[members[q]]] / wunit
            mh += heights[rects[members[q]]] / hunit
        mw /= n
        mh /= n
        sw = 0.0
        sh = 0.0
        for q in range(a, b):
            sw += (widths[rects[members[q]]] / wunit - mw) ** 2
            sh += (heights[rects[members[q]]] / hunit - mh) ** 2
        total += sw + sh
    return total / m if m > 0 else 0.0
