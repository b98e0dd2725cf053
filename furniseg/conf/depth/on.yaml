# Depth is used: depth edge forest, depth cues in the shape prior.
enabled: true
