# No objectness stage: the weights are the weighting's p(l | r, I) (times its own cue, if
# it has one) -- the paper's setting, for the ablation.
name: none
