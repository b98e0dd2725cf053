# Each side of a selected box moved onto the innermost strong grey edge near it
# (furniseg/plugins/refine/snap.py; docs/selection.md): the element's face, not the gap.
name: snap
reach: 0.08            # how far a side may move: this share of the box's width or height ...
max_px: 12             # ... at most this many front pixels (and at least 2)
min_edge: 0.1          # a side with no edge this strong (gradient / its 95th percentile) stays
