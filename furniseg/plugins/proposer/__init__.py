"""Rectangle proposers (``proposer`` group): IE candidates from line pairs (paper §3.1.1)."""
