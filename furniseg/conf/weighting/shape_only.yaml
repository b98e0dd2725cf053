# Shape-only weighting: probabilistic SVM on relative width, height, aspect (+ depth cues
# with depth=on) times the label prior. use_depth comes from the depth group.
name: shape_only
prior: true     # multiply in the training label frequencies p(l)
svm_c: 3.0      # C of the RBF SVM (balanced class weights, Platt-calibrated)
handles: true   # with depth: where protruding handles sit in the rectangle
context: false  # layout context from the image's straight edges (codebook_svm has it on)
grips: true     # with depth: cut-in grips count as handles (recesses narrower than a handle)
