# P(proposal is one whole element), learned on the training images' real proposal pools
# (furniseg/plugins/objectness/learned.py); multiplied into the entry weights of E_w.
name: learned
fit_images: null     # training fronts whose pools are generated for it, evenly spaced (null: all; the main job's
                     # folds have 120; 80: -1.7 F1; a cap of 120 on 320 training images: -1.7 F1, -2.2 combined,
                     # docs/results.md)
iou: 0.75            # a proposal is an element if its IoU with a true one exceeds this (0.65, the evaluation's: -0.7 F1 depth on, -1.6 off; 0.7: F1 -0.1, combined +0.5, precision -1.4 over seeds 0-2; depth off +0.35 / +0.85 / -1.0 over seeds 0-1; docs/objectness.md)
max_rows: 40000      # training rows per stage, randomly subsampled above this (with context: each cross-fitted model gets (parts - 1) / parts of it)
iterations: 300      # boosted trees (150 at 0.2: main job -1.0 F1 for -7 % time; docs/objectness.md)
learning_rate: 0.1
leaves: 63           # max leaf nodes per tree
min_leaf: 20         # min training rows per leaf (HGB default)
l2: 0.0              # L2 regularisation of the leaf values
valleys: true        # signed thin-valley cues (gaps farther/darker than their sides)
context: true        # stacked second stage over the pool's relations (parents, children, twins, rivals)
repeats: false       # context stage also reads each box's repeats: same-size boxes right above/below or beside it, aligned (context.py)
rounds: 1            # context stages (2: a third re-reads the relations from the second's scores)
steps: false         # with depth: signed depth steps at the sides (a shelf is a recess on every side)
recess: true         # with depth: how far behind its nearest surroundings the rest of them lie (cues.depth_recess; docs/objectness.md)
shape: full          # shape cues: full (+ size relative to the front), scale_free (aspect, border distance), none
handles: true        # handle layout inside the box (the handle detectors of furniseg/ops/handles.py, unlearned); fewer merges, F1 +0.7, combined +1.3 depth on (docs/objectness.md)
copies: 0            # photometric copies of each training front (contrast, light, blur, noise; depth noise, dropouts)
parts: 4             # the stack's cross-fitting: 4 first-stage models, each fitted without one quarter of the images (2 = halves: F1 -1.1, combined -1.7 over seeds 0-2; docs/objectness.md)
edge_cues: true      # cues read from the learned edge map; trained on held-out edge maps (docs/objectness.md)
seed: 0
