# The paper's full energy (Eq. 5): E_c + E_o + E_w + E_ls + E_lv + E_s.
# Release settings except E_s (Eq. 11): divisor -100, i.e. E_s = +K/100 (+0.25 when K = 1),
# a small cost per element instead of the release's reward -K/10. On real pools the cover
# term cannot tell one door from the same door cut in two (same area), and the label-
# normalised weights call each piece a confident drawer, so -K/10 made every such split pay
# (21.8 elements for 6.7 true). Chosen on one half of the cached pools, reported on the
# other (python benchmarks/bench_pipeline.py --tune; README_SECTION.md). The release's
# value is divisor: 10.0, the paper's printed -K/N is divisor: null.
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15, hard_threshold: 0.15, hard_penalty: 1000.0}
  weight: {weight: 1.0}
  label_smoothing: {weight: 1.0, tol: 10.0}
  layout_variance: {weight: 1.0, tol: 10.0, scale: front}
  state_size: {weight: 1.0, divisor: -100.0, single_penalty: 0.25}
