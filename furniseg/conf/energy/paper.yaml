# The release's energy as coded (the authors' release): the six terms, E_w the mean of 1 - p,
# E_s = -K/10 (+0.25 when K = 1). For comparison with +energy=full (our measured changes).
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15, hard_threshold: 0.15, hard_penalty: 1000.0}
  weight: {weight: 1.0, form: mean}
  label_smoothing: {weight: 1.0, tol: 10.0}
  layout_variance: {weight: 1.0, tol: 10.0, scale: front}
  state_size: {weight: 1.0, divisor: 10.0, single_penalty: 0.25}
