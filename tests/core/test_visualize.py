"""The run's pictures: quiet matplotlib, the proposals picture and the overlays' marks."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_first_picture_prints_no_font_cache_line(tmp_path):
    """A first run (empty matplotlib cache, so the font cache really is built) under a root
    logger at INFO, as Hydra sets it: no font-cache line, other matplotlib warnings kept."""
    script = textwrap.dedent(
        """
        import logging, sys
        import numpy as np
        logging.basicConfig(level=logging.INFO, stream=sys.stderr)
        from furniseg.app import visualize as vis
        vis.confusion_png(sys.argv[1], np.eye(3, dtype=int), "t")
        fm = logging.getLogger("matplotlib.font_manager")
        fm.warning("Matplotlib is building the font cache; this may take a moment.")
        fm.warning("findfont: Font family 'NoSuchFont' not found.")
        """
    )
    cache = tmp_path / "mplconfig"
    cache.mkdir()
    env = dict(os.environ, MPLCONFIGDIR=str(cache), PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "c.png")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert any(cache.iterdir())  # the cache was built by this process
    said = done.stdout + done.stderr
    assert "font cache" not in said and "fontManager" not in said, said
    assert "NoSuchFont" in said  # a real warning still comes through
    assert (tmp_path / "c.png").stat().st_size > 0
