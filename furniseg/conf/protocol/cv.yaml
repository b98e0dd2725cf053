# k-fold cross-validation over `data`; folds fixed by `seed`.
name: cv
folds: 4
