# line_pairs tuned for pool recall, not for the end result: proposer=line_pairs_recall.
# Measured (docs/proposals.md): proposals/recall 0.941 -> 0.951 (depth on), pool 1001 -> 949,
# perturbed 0.897 -> 0.927, depth off 0.920 -> 0.938 (bench_proposals.py); but the main job's
# structure F1 falls 78.0 -> 74.5 (combined 70.9 -> 67.8): the objectness stage does not yet
# profit from these pools. For studying the pool's ceiling or a selection of your own.
defaults:
  - line_pairs
  - _self_

min_border_fraction: 0.55  # a side needs only this share near an edge
cluster_iou: 0.8           # near-duplicates above this IoU clustered to one
cross_max: 0.9             # unions cut through by their own interior line ranked last
