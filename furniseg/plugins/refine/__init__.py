"""Refine plugins: where the selected boxes' sides end up (before handles and 3D)."""
