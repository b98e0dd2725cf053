"""Line detectors (``lines`` group): axis-parallel lines of the edge map."""
