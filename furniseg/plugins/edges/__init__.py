"""Edge detectors (``edges`` group): Canny and the paper's supervised edge forest."""
