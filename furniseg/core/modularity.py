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
