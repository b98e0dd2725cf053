# @package _global_
# The paper's Fig. 6: one child run per energy preset of conf/energy/ (every term alone and
# the combinations up to the full energy).
#   python -m furniseg +experiment=energy_ablation [depth=on]
#   python -m furniseg.compare experiment=energy_ablation
defaults:
  - /energy: full

tracking:
  experiment: energy_ablation

hydra:
  mode: MULTIRUN
  callbacks:
    mlflow_sweep:
      compare: true     # print furniseg.compare's tables when the sweep has ended
  sweeper:
    params:
      energy: glob(*)
