"""Articulation plugins: the hinge side of each selected door (robot output)."""
