# @package _global_
# Depth on and off with the full energy (everything else as configured).
#   python -m furniseg +experiment=depth
#   python -m furniseg.compare experiment=depth
defaults:
  - /energy: full

tracking:
  experiment: depth

hydra:
  mode: MULTIRUN
  callbacks:
    mlflow_sweep:
      compare: true     # print furniseg.compare's tables when the sweep has ended
  sweeper:
    params:
      depth: on,off
