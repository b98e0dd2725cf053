# The 2016 baseline [26] (Pohlen et al.): shape bounds on K over the confident hypotheses,
# pruning, one fixed-K annealing chain (exchange moves only) per K in [cover number, packing
# number], the most modular answer. Per chain the same schedule as optimizer=rjmcmc (T 1 ->
# 0.001, alpha 0.97, 1000 proposals per temperature = 227k proposals), so each chain costs
# one rjMCMC run and the speed comparison (benchmarks/bench_baseline.py) is like for like.
# Labels = argmax of the weighting; +experiment=paper_tables runs this row with depth=off
# (conf/row/baseline.yaml).
name: pohlen
T0: 1.0
T_min: 0.001
alpha: 0.97
steps_per_temp: 1000
patience: 0      # as optimizer=rjmcmc (like for like); 10 would keep the baseline's F1 at 1/4 the time
overlap_threshold: 0.15   # packing / feasibility: max overlap share of the smaller area
confidence: 0.3           # packing over rectangles with max_l w(r,l) = objectness x p(l|r) >= this
                          # (<= 1/3 keeps all when there is no objectness stage; 0 = shape only)
cover_fraction: 0.9       # "covers the front well": >= this share of the front area
iou: 0.45                 # pruning: keep hypotheses with IoU >= this to a packing rectangle
iou_modular: 0.8          # ... or >= this to a modular one
modular_tol: 30.0         # px: a packing rectangle with a partner this close in w and h is modular
tree_tol: 10.0            # px: the modularity tree's link, for the most-modular choice
packing_iterations: 100   # iterated local search rounds for the packing number
k_max: 64                 # cap on the packing number (the compiled chain holds <= 64)
fixed_k: null             # an int: one chain at that K instead of the bounds
backend: auto
