# The paper's weighting (Eq. 1-2): appearance codebooks x probabilistic-SVM shape prior
# (depth cues with depth=on) x label prior. use_depth comes from the depth group.
# Measured choices (benchmarks/bench_weighting.py) are noted where they leave the release.
name: codebook_svm
appearance: true     # factor switches, for ablations
shape: true
prior: true
patch_size: 32       # M (release: 100; 32 is as accurate and several times faster)
channels: oriented   # |dx|, |dy| patches (paper: gradient magnitude, `magnitude`)
words: [4, 4, 2]     # J codewords for door, drawer, shelf (release)
sigma: 1.3           # Gaussian smoothing of the patch, patch px (release: 4 at M=100)
border: 3            # ring of patch px zeroed (release: 4 at M=100)
flip: true           # add horizontally mirrored training patches
sum_to_one: true     # pi on the simplex (paper); false: sum(pi) <= 1 (release)
restarts: 3
iterations: 100
max_patches: 3000    # per class, training patches subsampled above this
calibrate: true      # map held-out codebook residuals to likelihoods (logistic regression)
cues: true           # add brightness/contrast/texture/colour/handle-layout cues to it
handles: true        # handle cue: compact blobs (RGB, appearance) and protrusions (depth, shape prior)
context: true        # layout context in the shape prior: straight image edges repeating the
                     # rectangle above/below/beside it, its position in the front (never the
                     # other proposals, so oracle and pool scoring read the same cue)
grips: true         # with depth: handles cut into the front (finger grips, cup pulls) count
                     # as handles too (recesses narrower than a handle, in the depth cue)
inner_folds: 3       # inner folds of the held-out residuals
tau: 0.05            # only with calibrate: false: p(I|r,l) = exp(-error/tau) (release 0.01)
temper: 1.5          # exponent of the appearance factor if learn_exponents is false
learn_exponents: true  # factor exponents of Eq. 1 learnt on held-out factor outputs
svm_c: 3.0
seed: 0
