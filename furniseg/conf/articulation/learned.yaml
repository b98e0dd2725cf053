# Hinge side of each door: a classifier over the door's layout, its detected handle and its
# neighbours (furniseg/plugins/articulation/learned.py; benchmarks/dev_robot_stages.py).
name: learned
mass: true             # also the RGB handle-mass layout in the door (ops.handles): a soft cue where no handle was detected
depth_mass: false      # with depth: also the depth handle-mass layout (slower, no gain measured)
model: boosting        # boosting (gradient-boosted trees) or forest (random forest, ~50x slower to predict)
n_estimators: 100      # boosting iterations (forest: trees)
learning_rate: 0.1     # of the boosting
min_samples_leaf: 3    # training doors per leaf
neighbour_tol: 0.03    # a door beside another within this fraction of the front's long side is its neighbour
seed: 0                # random state
