# Split/merge augmentation (paper §3.1.1). Lengths are fractions of the front's longer side.
name: split_merge
split: true
merge: true
max_iou: 0.85              # a new rectangle is added only if IoU <= this with the whole pool
split_min_area: 0.01       # split only rectangles of at least this share of the front (release: 0.2)
split_min_fraction: 0.8    # histogram peak: share of the row/column on an edge
split_min_piece: 0.1       # both pieces at least this share of the parent's side
split_margin: 4            # px ignored at the rectangle's own border
split_tol: 1               # px across the cut within which edge pixels count
split_peak_radius: 3       # px: peaks closer than this are one
merge_size_tol: 0.04       # height (side by side) / width (stacked) difference (release: 20 px)
merge_offset_tol: 0.04     # centre offset across the merge direction (release: 20 px)
merge_max_gap: 0.08        # gap (or overlap) between the two (release: 40 px)
max_new: 500               # cap on added rectangles (0 = none)
split_intervals: false      # true: every span between cuts (measured: no gain here)
split_ridge: true          # split histogram also counts thin dark/bright gap lines (furniseg/ops/images.py)
ridge_sigma: 2.0           # px: Gaussian scale of the second derivative (2.0 survives blur better than 1.0)
ridge_k: 5.0               # ridge = |d2I| >= k x its image median, a local max across the line
repeat: true               # propose the same-size twins of every box (augment/repeat.py)
repeat_steps: 2            # shifts by 1..steps of the box's own height / width
repeat_min_support: 0.6    # a twin's two sides along the shift: this share near edges (incl. ridge)
repeat_min_far: 0.0        # its far side (often the lineless border itself)
repeat_rdt: 3              # px: "near" for that test (chessboard distance)
repeat_max_new: 300        # cap on twins, apart from max_new
