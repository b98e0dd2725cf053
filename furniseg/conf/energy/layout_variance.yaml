# Ablation (paper Fig. 6): layout variance energy E_lv alone (Eq. 10).
terms:
  layout_variance: {weight: 1.0, tol: 10.0}
