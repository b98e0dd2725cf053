"""Handle plugins: the handles, knobs and grips of each selected element (robot output)."""
