# @package _global_
# Views at an angle: every image of the built-in set seen by a turned camera (docs/dataset.md,
# views at an angle), with the front given (its quad, rectified) and found (front=auto), depth
# on and off: four children, what benchmarks/bench_front.py --end-to-end reports per view.
#   python -m furniseg +experiment=angled [data.n=80 protocol.folds=2]
#   python -m furniseg.compare experiment=angled
defaults:
  - /energy: full

data:
  angled: 1.0

tracking:
  experiment: angled

hydra:
  mode: MULTIRUN
  callbacks:
    mlflow_sweep:
      compare: true     # print furniseg.compare's tables when the sweep has ended
  sweeper:
    params:
      depth: on,off
      front: given,auto
