# The paper's weighting (Eq. 1-2): appearance codebooks x probabilistic-SVM shape prior
# (depth cues with depth=on) x label prior. use_depth comes from the depth group.
name: codebook_svm
appearance: true     # factor switches, for ablations
shape: true
prior: true
patch_size: 32       # M (release: 100; 32 measured as accurate and ~10x faster)
words: [4, 4, 2]     # J codewords for door, drawer, shelf (release)
sigma: 1.3           # Gaussian smoothing of the patch, patch px (release: 4 at M=100)
border: 1            # ring of patch px zeroed (release: 4 at M=100)
flip: true           # add horizontally mirrored training patches
sum_to_one: true     # pi on the simplex (paper); false: sum(pi) <= 1 (release)
restarts: 3
iterations: 100
max_patches: 3000    # per class, training patches subsampled above this
tau: 0.05            # appearance temperature: p(I|r,l) = exp(-error/tau) (release 0.01)
svm_c: 3.0
seed: 0
