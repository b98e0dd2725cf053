# RGB only: no plugin reads the depth map (Front.depth is None).
enabled: false
