# Ablation (paper Fig. 3b / Fig. 6): overlap energy E_o alone (Eq. 7, with the hard penalty).
terms:
  overlap: {weight: 1.0, lambda_o: 0.15}
