# rjMCMC with simulated annealing, fast schedule (measurements: docs/selection.md, "Speed and
# the schedule"; on the pipeline's pools shorter schedules stay within ~1 F1 down to alpha 0.90
# x 300 and the frozen stop loses 30+: bench_baseline.py --n 40 --sweep 3, docs/baseline.md).
# The release's schedule is optimizer=rjmcmc_release.
name: rjmcmc
T0: 1.0
T_min: 0.001
alpha: 0.97
steps_per_temp: 1000
patience: 0      # >0: stop once the best energy has not fallen for this many temperatures (-31.8 F1 at 10: the chain is still hot; docs/baseline.md)
max_elements: 64
late_fraction: 0.1
backend: auto
