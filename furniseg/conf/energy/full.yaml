# The paper's full energy (Eq. 5): E_c + E_o + E_w + E_ls + E_lv + E_s, with two measured
# changes from the release (benchmarks/bench_pipeline.py; docs/selection.md):
# * E_w summed, not averaged (form: sum, offset 0.45): every element pays 0.45 and earns its
#   weight p(l | r, I) x objectness, so a rectangle the objectness stage doubts is not
#   worth adding; the paper's mean is scale-free in K and cannot refuse one. With oracle
#   objectness the sum (offset 0.6) reaches F1 0.933 (the pool's ceiling 0.936), the mean
#   0.864 (benchmarks/bench_objectness.py, oracle rows; docs/selection.md). On the main job's pools of
#   seeds 0-2 (benchmarks/bench_pipeline.py --seeds 2, the same pools for every offset)
#   F1 is flat from 0.35 to 0.5 (85.0-85.2) and combined rises as the offset falls:
#   0.45 gives combined 77.1 against 76.3 at 0.55 (every seed up), precision -0.3
#   (docs/selection.md).
# * E_s (Eq. 11) divisor -100: a small cost per element (+K/100, +0.25 when K = 1) instead
#   of the release's reward -K/10, which paid for every cut of a door into pieces.
# +energy=paper is the release's energy, unchanged.
terms:
  cover: {weight: 1.0}
  overlap: {weight: 1.0, lambda_o: 0.15, hard_threshold: 0.15, hard_penalty: 1000.0}
  weight: {weight: 1.0, form: sum, offset: 0.45}
  label_smoothing: {weight: 1.0, tol: 10.0}
  layout_variance: {weight: 1.0, tol: 10.0, scale: front}
  state_size: {weight: 1.0, divisor: -100.0, single_penalty: 0.25}
