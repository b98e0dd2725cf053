# Ablation (paper Fig. 6): state size energy E_s alone (Eq. 11, release divisor 10).
terms:
  state_size: {weight: 1.0}
