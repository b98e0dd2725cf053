"""Rectangle weighting p(l | r, I) (paper §3.1.2, Eq. 1–2).

* ``features``: shape-prior features of rectangles (relative size, aspect, depth cues).
* ``shape_prior``: the probabilistic SVM p(r | l) and the label prior p(l).
* ``patches``: the M×M resampled gradient-magnitude patches the codebooks describe.
* ``codebook``: simplex-constrained codebook fit (Eq. 2), vectorised, and codebook learning.
* ``context``: cues from a rectangle's surroundings (straight edges beside it).
* handle cues (where handles and knobs sit: RGB blobs, depth protrusions) are shared with
  the objectness and live in ``furniseg/ops/handles.py``.
* ``pooling``: the factor exponents of Eq. 1, learnt on held-out factor outputs.
* ``shape_only`` / ``codebook_svm``: the registered weighting models.
"""
