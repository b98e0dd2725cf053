# Ablation (paper Fig. 3d / Fig. 6): E_c + E_o.
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15}
