# Ablation (paper Fig. 3c / Fig. 6): rectangle weight energy E_w alone (Eq. 8).
terms:
  weight: {weight: 1.0}
