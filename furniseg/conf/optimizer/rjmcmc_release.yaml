# rjMCMC with the authors' release schedule: T 100 -> 0.01, alpha 0.995, 1000 proposals per
# temperature (~1.84M proposals per image).
name: rjmcmc
T0: 100.0
T_min: 0.01
alpha: 0.995
steps_per_temp: 1000
patience: 0      # >0: stop once the best energy has not fallen for this many temperatures
max_elements: 64
late_fraction: 0.1
backend: auto
