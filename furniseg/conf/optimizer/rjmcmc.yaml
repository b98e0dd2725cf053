# rjMCMC with simulated annealing, fast schedule (measurements: docs/selection.md, "Speed and
# the schedule"; shorter schedules and the frozen stop lose F1 on the pipeline's pools:
# bench_baseline.py --sweep 3). The release's schedule is optimizer=rjmcmc_release.
name: rjmcmc
T0: 1.0
T_min: 0.001
alpha: 0.97
steps_per_temp: 1000
patience: 0      # >0: stop once the best energy has not fallen for this many temperatures (-13 F1 at 10)
max_elements: 64
late_fraction: 0.1
backend: auto
