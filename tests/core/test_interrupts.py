"""A Ctrl-C that lands inside compiled (numba) code arrives as a SystemError chained to the
KeyboardInterrupt; the command-line layer must still treat it as an interrupt (exit 130)."""

from __future__ import annotations

import pytest

from furniseg.core.cli import guarded
from furniseg.core.errors import interrupt_in


def _interrupt_inside_compiled_code() -> None:
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:  # what numba's dispatcher does with a pending signal
        raise SystemError("CPUDispatcher(<f>) returned a result with an exception set") from exc


def test_interrupt_in_finds_the_interrupt_down_the_chain():
    with pytest.raises(SystemError) as info:
        _interrupt_inside_compiled_code()
    assert interrupt_in(info.value)
    assert interrupt_in(KeyboardInterrupt())
    try:
        raise ValueError("inner")
    except ValueError as inner:
        plain = SystemError("outer")
        plain.__context__ = inner
    assert not interrupt_in(plain)
    loop = SystemError("a")  # a cycle in the chain ends the walk
    loop.__context__ = SystemError("b")
    loop.__context__.__context__ = loop
    assert not interrupt_in(loop)


def test_guarded_exits_130_on_an_interrupt_inside_compiled_code(capsys):
    with pytest.raises(SystemExit) as info:
        guarded(_interrupt_inside_compiled_code)
    assert info.value.code == 130
    assert "interrupted" in capsys.readouterr().err


def test_guarded_lets_other_internal_errors_through():
    def boom() -> None:
        raise SystemError("a real bug")

    with pytest.raises(SystemError, match="a real bug"):
        guarded(boom)
