# Ablation (paper Fig. 3e / Fig. 6): E_c + E_o + E_w.
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15}
  weight: {weight: 1.0}
