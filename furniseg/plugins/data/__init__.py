"""Dataset plugins: ``synthetic`` (generated and cached) and ``coco`` (any folder in the layout)."""
