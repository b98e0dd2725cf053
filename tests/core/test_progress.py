"""Progress: no bar in a non-interactive log, one debug line per item."""

from __future__ import annotations

import logging

from furniseg.app.progress import progress


def test_quiet_without_a_terminal_and_debug_lines(capsys, caplog) -> None:
    with caplog.at_level(logging.DEBUG, logger="furniseg"):
        got = list(progress(iter(range(3)), total=3, desc="fold 0", name=lambda i: f"img{i}"))
    assert got == [0, 1, 2]
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""  # stderr is not a TTY under pytest
    lines = [r.getMessage() for r in caplog.records if r.name == "furniseg"]
    assert len(lines) == 3 and lines[0].startswith("fold 0: item 1/3 (img0)")


def test_silent_at_info_level(caplog) -> None:
    with caplog.at_level(logging.INFO, logger="furniseg"):
        list(progress(range(5), total=5, desc="x"))
    assert not [r for r in caplog.records if r.name == "furniseg"]
