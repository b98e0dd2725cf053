# k-fold cross-validation over `data`; folds fixed by `seed`.
name: cv
folds: 4
parallel_folds: true   # with n_jobs > 1: folds side by side, one worker process per core running whole folds (a lone fold leaves a core idle in its serial stretches: main job 11 % less wall for the same work, python benchmarks/bench_folds.py); false: one fold at a time on n_jobs cores. The result does not change.
