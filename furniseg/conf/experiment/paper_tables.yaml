# @package _global_
# The paper's Tables 1-3: the baseline [26], ours without depth, ours with depth, on the same
# data and folds (one seed), as one sweep: a parent run with three children.
#   python -m furniseg +experiment=paper_tables
#   python -m furniseg.compare experiment=paper_tables
# The rows are zipped, not multiplied, by sweeping one `row` group (conf/row/) whose options
# each set several groups at once.
defaults:
  - /energy: full
  - /row: rgbd

tracking:
  experiment: paper_tables

hydra:
  mode: MULTIRUN
  callbacks:
    mlflow_sweep:
      compare: true     # print furniseg.compare's tables when the sweep has ended
  sweeper:
    params:
      row: baseline,rgb,rgbd
