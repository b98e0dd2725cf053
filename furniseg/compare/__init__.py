"""``python -m furniseg.compare``: the tables and charts of a sweep's runs
(``furniseg.app.compare`` does the work; docs/experiments.md, "Comparing runs")."""

from furniseg.app.compare import Report, compare

__all__ = ["Report", "compare"]
