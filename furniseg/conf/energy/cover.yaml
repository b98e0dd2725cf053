# Ablation (paper Fig. 3a / Fig. 6): cover energy E_c alone (Eq. 6).
terms:
  cover: {weight: 1.0}
