# Supervised random-forest semantic edges (paper §3.1.1; furniseg/plugins/edges/forest.py).
# One forest on RGB, and with depth=on one on depth, OR-fused; trained in each fold's fit.
name: forest
estimator: random_forest   # or extra_trees
n_estimators: 24
max_depth: 18
min_samples_leaf: 8        # with max_depth bounds the trained size (~1-2 MB, limit 50 MB)
max_features: 0.3          # share of features tried per split
max_samples: 40000         # bootstrap samples per tree (release: 100k)
samples_per_image: 1500    # positives per training front (as many negatives)
neg_distance: 2            # px: negatives are farther than this from every true border
threshold: 0.5             # edge probability -> binary
thin_edges: true           # keep only maxima across the edge direction (1-px lines)
candidate_threshold: 0.08  # normalised gradient below which a pixel is "no edge" unasked
depth_candidate_threshold: 0.5   # mm/px relief gradient, same role for the depth forest
max_candidates: 0.25       # at most this share of the front goes through a forest
with_canny: true           # OR Canny into the map for the acceptance test (as the release)
canny_scales: [0.75, 1.3]
border: 1
ridge_sigma: 2.0           # px: scale of the gap-line (ridge) layer, furniseg/ops/images.py
ridge_k: 5.0               # ridge = |d2I| >= k x its median (0 = no ridge layer)
seed: 0
merge_held_out: true       # with objectness.edge_cues: this forest is the held-out half forests' trees (tree i from half i mod 2), not a third forest grown on all fronts (edges/forest.py)
