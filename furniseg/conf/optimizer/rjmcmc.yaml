# rjMCMC with simulated annealing, fast schedule (see furniseg/plugins/energy/README_SECTION.md
# for the measurement behind it). The release's schedule is optimizer=rjmcmc_release.
name: rjmcmc
T0: 1.0
T_min: 0.001
alpha: 0.97
steps_per_temp: 1000
patience: 0               # >0: stop a chain once its best energy has not fallen for this many temperatures
max_elements: 64
late_fraction: 0.1
backend: auto
