# Axis-parallel Hough lines with the release's adaptive threshold (see furniseg/plugins/lines/hough.py).
name: hough
threshold_start: 30.0   # votes; raised by threshold_step until <= max_lines H+V lines remain
threshold_step: 10.0
max_lines: 40           # release: 30; 40 measured +0.06 recall (bench_proposals)
merge_tol: 3.0          # px: weaker lines this close to a stronger one are dropped (release: 1.5)
score: run              # run: longest gap-tolerant run of edge pixels; count: plain Hough votes
max_gap: 8              # px of gap bridged inside a run (= 2 x proposer.rdt: the acceptance test's
                        # own tolerance; 3 -> 8 measured +0.027 recall, +0.064 perturbed)
thickness: 1            # px: votes gathered from +-thickness rows/columns (0 = 1-px accumulator)
layer: ""               # edge-map layer to vote on ("" = the binary map)
extra_layers: [ridge, depth_binary]   # edge-map layers voted apart, each with its own budget
extra_max_lines: 12     # lines per extra layer (0 = vote on the main map only)
extra_max_gap: -1       # gap bridged on the extra layers (-1 = max_gap)
