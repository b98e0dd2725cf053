# The paper's full energy (Eq. 5): E_c + E_o + E_w + E_ls + E_lv + E_s, release settings.
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15, hard_threshold: 0.15, hard_penalty: 1000.0}
  weight: {weight: 1.0}
  label_smoothing: {weight: 1.0, tol: 10.0}
  layout_variance: {weight: 1.0, tol: 10.0, scale: front}
  state_size: {weight: 1.0, divisor: 10.0, single_penalty: 0.25}
