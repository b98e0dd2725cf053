# Rectangles from all pairs of horizontal x vertical lines, accepted when the border is near edges.
name: line_pairs
rdt: 4                     # chessboard distance (px) border pixel -> nearest edge pixel
min_spacing: 5.0           # px between the two lines of a pair
min_size: 0.064            # min width/height as a fraction of the front's longer side (32 px at 500; also
                           # the generator's floor: for smaller elements 0.04 with max_proposals 800, docs/proposals.md)
min_border_fraction: 0.7   # each side at least this share near an edge (1.0 = the release's strict rule)
cluster_iou: 0.95          # duplicates above this IoU are clustered to one (paper)
max_proposals: 700         # keep the best-ranked ones (0 = no cap); 700 with lines.max_gap 8
                           # keeps the pool at its former size (augmentation recovers the rest)
accept_layers: [ridge]     # edge-map layers that also count as border evidence (gap lines)
rank: min                  # order under the cap: weakest side, then larger (mean: mean of the sides)
cross_max: 0.0             # > 0: rectangles cut through by an interior line (>= this near-edge
                           # share across: unions) go after all others. 0.9 with cluster_iou 0.8,
                           # min_border_fraction 0.55: recall 0.941 -> 0.951 but selection F1
                           # -0.03 (docs/proposals.md), so off by default
