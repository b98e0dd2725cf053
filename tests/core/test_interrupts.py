"""A Ctrl-C that lands inside compiled (numba) code arrives as a SystemError chained to the
KeyboardInterrupt; the command-line layer must still treat it as an interrupt (exit 130).
A SIGTERM is an interrupt too (exit 143)."""

from __future__ import annotations

import os
import signal
import time

import pytest

from furniseg.app import signals as errors
from furniseg.app.cli import guarded
from furniseg.app.signals import interrupt_in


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


def test_guarded_turns_sigterm_into_an_interrupt_that_exits_143(monkeypatch, capsys):
    """SIGTERM (``kill``, a scheduler's time limit) takes the Ctrl-C path -- ``finally``
    blocks and ``except KeyboardInterrupt`` clean-ups run -- and exits 143; the process's
    own SIGTERM handler is back afterwards."""
    monkeypatch.setattr(errors, "_TERMINATED", False)
    before = signal.getsignal(signal.SIGTERM)
    cleaned: list[str] = []

    def long_job() -> None:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(10)
            raise AssertionError("SIGTERM did not stop the job")
        except KeyboardInterrupt as exc:
            cleaned.append(type(exc).__name__)
            raise

    with pytest.raises(SystemExit) as info:
        guarded(long_job)
    assert info.value.code == 143
    assert cleaned == ["Terminated"]
    assert "terminated" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before


def test_an_error_after_a_sigterm_is_part_of_the_stop(monkeypatch, capsys):
    """A worker killed by the same SIGTERM surfaces as an ordinary error in the parent
    (BrokenProcessPool); once a SIGTERM has arrived it exits 143, not 1 with a traceback."""
    monkeypatch.setattr(errors, "_TERMINATED", True)

    def broken() -> None:
        raise RuntimeError("A process in the process pool was terminated abruptly")

    with pytest.raises(SystemExit) as info:
        guarded(broken)
    assert info.value.code == 143
    monkeypatch.setattr(errors, "_TERMINATED", False)
    with pytest.raises(RuntimeError):
        guarded(broken)


def test_a_launchers_own_sigterm_handler_is_left_alone(monkeypatch):
    """submitit's jobs bypass SIGTERM (Slurm sends it ahead of a preemption they requeue
    after); inside such a job the run must not turn it into a stop."""
    monkeypatch.setattr(errors, "_TERMINATED", False)
    seen: list[int] = []
    before = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:

        def job() -> str:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)  # the handler runs between bytecodes
            return "went on"

        assert guarded(job) == "went on"
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, before)


@pytest.fixture
def python_sigint():
    """SIGINT with Python's own handler, as in a terminal (a shell's background job, CI's
    perhaps, starts with SIGINT ignored); the previous handler is back afterwards."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["sigterm", "sigint"])
def test_forwarding_stops_the_workers_first_and_waits_for_them(monkeypatch, python_sigint, sig):
    """A sweep's launching process (``forward=True``) passes SIGTERM -- and SIGINT, as a
    SIGTERM -- on to its child processes, waits until they have exited, then raises
    :class:`Terminated` (KeyboardInterrupt) itself; a child that ignores the signal is
    waited for only up to the grace period."""
    import subprocess
    import sys

    monkeypatch.setattr(errors, "_TERMINATED", False)
    monkeypatch.setattr(errors, "_INTERRUPTED", False)
    block = errors.stop_on_sigterm if sig == signal.SIGTERM else errors.stop_once_on_sigint
    raised = errors.Terminated if sig == signal.SIGTERM else KeyboardInterrupt
    monkeypatch.setattr(errors, "FORWARD_GRACE_S", 1.5)
    # one worker that cleans up for 0.5 s after its SIGTERM, one that ignores SIGTERM
    slow = (
        "import signal, sys, time\n"
        "signal.signal(signal.SIGTERM, lambda *a: (time.sleep(0.5), sys.exit(0)))\n"
        "print('ready', flush=True)\n"
        "time.sleep(60)\n"
    )
    stubborn = (
        "import signal, time\n"
        "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "print('ready', flush=True)\n"
        "time.sleep(60)\n"
    )
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        for code in (slow, stubborn)
    ]
    try:
        for p in procs:
            assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        assert {p.pid for p in procs} <= set(errors.child_processes())
        t0 = time.monotonic()
        with pytest.raises(raised), block(forward=True):
            os.kill(os.getpid(), sig)
            time.sleep(10)
        waited = time.monotonic() - t0
        assert procs[0].poll() == 0  # it got the signal and finished its clean-up
        assert procs[1].poll() is None  # it ignored it ...
        assert 1.4 < waited < 5  # ... and was waited for up to the grace period only
    finally:
        for p in procs:
            p.kill()
            p.wait()
    assert not errors.running(procs[1].pid)


def test_a_sweep_worker_stops_on_the_first_sigint_and_finishes_its_clean_up(
    monkeypatch, python_sigint
):
    """In a joblib sweep's worker a Ctrl-C arrives twice -- from the terminal to the whole
    process group, then passed on by the launching process as a SIGTERM -- and a user may
    press it twice: the first raises KeyboardInterrupt, the later ones must not cut the
    job's clean-up short. Outside a sweep worker SIGINT is left as it is."""
    monkeypatch.setattr(errors, "_TERMINATED", False)
    monkeypatch.setattr(errors, "_INTERRUPTED", False)
    monkeypatch.delenv(errors.WORKER_OF_ENV, raising=False)
    with errors.stop_once_on_sigint():
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    monkeypatch.setenv(errors.WORKER_OF_ENV, str(os.getpid() + 1))
    cleaned: list[str] = []
    with pytest.raises(SystemExit) as info, errors.stop_on_sigterm(), errors.stop_once_on_sigint():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(10)
            raise AssertionError("SIGINT did not stop the job")
        except KeyboardInterrupt:
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the handlers run between bytecodes
            cleaned.append("done")
            raise SystemExit(130) from None
    assert info.value.code == 130 and cleaned == ["done"]
    assert not errors.terminated()  # the SIGTERM was part of the stop: exit 130, not 143
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_only_a_sweeps_worker_process_counts_as_one(monkeypatch):
    monkeypatch.delenv(errors.WORKER_OF_ENV, raising=False)
    assert not errors.in_sweep_worker()
    monkeypatch.setenv(errors.WORKER_OF_ENV, str(os.getpid()))  # the launching process
    assert not errors.in_sweep_worker()
    monkeypatch.setenv(errors.WORKER_OF_ENV, str(os.getpid() + 1))
    assert errors.in_sweep_worker()


_POOL = """
import os, sys, time
from pathlib import Path
from joblib import Parallel, delayed
from furniseg.app import signals

out = Path(sys.argv[1])
os.environ[signals.WORKER_OF_ENV] = str(os.getpid())
os.environ[signals.STOPPED_DIR_ENV] = str(out / "stopped")
(out / "stopped").mkdir()

def job(i):
    from furniseg.app.cli import guarded

    def work():
        (out / f"started{i}").touch()
        try:
            time.sleep(60)
        finally:  # a clean-up of 0.2 s in one job, 2.2 s in the other
            time.sleep(0.2 + 2.0 * i)
            (out / f"cleaned{i}").touch()

    guarded(work)

with signals.stop_on_sigterm(forward=True):
    try:
        Parallel(n_jobs=2)(delayed(job)(i) for i in range(2))
    except KeyboardInterrupt:
        sys.exit(143)
"""


def test_stopped_sweep_workers_exit_together_so_none_is_killed_mid_clean_up(tmp_path):
    """A joblib pool SIGKILLs every remaining worker as soon as one exits: a stopped sweep
    worker that exited once its own clean-up was done would cut short the clean-up of a
    job still stopping beside it. With a real pool of two workers whose jobs take 0.2 s and
    2.2 s to clean up after a SIGTERM to the launching process, both finish."""
    import subprocess
    import sys

    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen([sys.executable, "-c", _POOL, str(tmp_path)], env=env)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (tmp_path / "started0").exists() and (tmp_path / "started1").exists():
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the pool ended before it could be stopped"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 143
    finally:
        proc.kill()
    assert (tmp_path / "cleaned0").exists()
    assert (tmp_path / "cleaned1").exists(), "the pool killed the slower job mid-clean-up"
    assert len(list((tmp_path / "stopped").iterdir())) == 2  # each said it had stopped
