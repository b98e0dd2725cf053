# furniseg root config. `energy` is deliberately not in the defaults: add it with
# `+energy=PRESET` (python -m furniseg +energy=full depth=on).
defaults:
  - data: synthetic
  - test_data: null      # used by protocol=transfer, e.g. test_data=coco test_data.root=DIR
  - protocol: cv
  - depth: "off"
  - edges: forest
  - lines: hough
  - proposer: line_pairs
  - augment: split_merge
  - weighting: codebook_svm
  - objectness: learned
  - moves: default
  - optimizer: rjmcmc
  - tracking: local
  - _self_

seed: 0
n_jobs: -1              # cores for one run (-1: all available, 1: this process only): folds side
                        # by side (protocol.parallel_folds), else per-image work and the parallel
                        # parts of training; the result does not change (docs/experiments.md).
                        # In a sweep whose launcher runs jobs side by side, -1 is the job's
                        # share of the cores.
front:
  long_side: 500        # the rectified front is resized so that its longer side has this many px
artifacts:
  overlays: 6           # how many test images per fold get overlay/edge/pool pictures
  traces: 3             # how many energy traces per fold are plotted

hydra:
  run:
    dir: runs/hydra/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    mlflow_sweep:
      _target_: furniseg.app.sweep.SweepCallback
