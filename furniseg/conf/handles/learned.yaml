# Handles, knobs and grips of each element: candidate regions from handle-like maps, scored
# by a learned classifier (furniseg/plugins/handles/learned.py; benchmarks/dev_robot_stages.py).
name: learned
kernels: [0.03, 0.07]          # black-/top-hat kernel sizes, fractions of the front's long side (depth maps use the largest)
thresholds: [0.2, 0.35, 0.55]  # each map thresholded at these fractions of its maximum in the element; components are candidates
ring: 0.01                     # share of the element's width/height dropped at its sides (its own border gaps do not count)
ring_px: 1.5                   # and this many pixels more on each side
min_area_px: 4                 # smallest component (pixels) that is a candidate
max_components: 5              # largest components kept per element, map and threshold
depth_floor_m: 0.004           # with depth: protrusion/recess (m) below this is noise
iou_pos: 0.5                   # training: a candidate is a handle if its (refined) IoU with a true one exceeds this
iou_neg: 0.3                   # training: ... and not one at or below this (near misses in between are left out)
both: true                     # also the larger of the dark and bright hats (a bar's highlight and shadow as one)
colour: true                   # also the colour distance from the element's dominant colour (Lab, top-hat)
screen_iter: 60                # boosted trees of a quick first classifier (near a handle or not; 0: none)
screen_keep: 8                 # detection refines and scores only each element's best this many candidates by it
refine: true                   # learned box refinement (4 boosted regressors of the side offsets), cross-fitted in training
reg_iou: 0.25                  # training: candidates refined towards a true handle they overlap by more than this
reg_iter: 150                  # boosted trees per refinement regressor
threshold: 0.1                 # handle probability a detection needs (0.1-0.2 best F1 on the dev seeds)
nms_iou: 0.2                   # a detection overlapping a better one by more than this (or holding its centre) is dropped
max_handles: 2                 # detections per drawer (a wide drawer has two knobs)
max_door_handles: 1            # detections per door (doors carry one handle)
max_iter: 300                  # boosted trees of the classifier
learning_rate: 0.08            # of the classifier and the regressors
max_leaf_nodes: 31             # per tree
min_samples_leaf: 20           # training rows per leaf
jitter_views: 1                # training: this many more views of each front with its boxes moved (the selected
                               # boxes a test front gives are a few per cent off the true ones) ...
jitter: 0.06                   # ... each side by up to this share of the box's width or height
seed: 0                        # random state of the boosting
