# Ablation (paper Fig. 6): label smoothing energy E_ls alone (Eq. 9).
terms:
  label_smoothing: {weight: 1.0, tol: 10.0}
