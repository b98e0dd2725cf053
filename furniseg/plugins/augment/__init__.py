"""Proposal-pool augmenters (``augment`` group): split/merge (paper §3.1.1) and none."""
