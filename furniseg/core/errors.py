"""Errors a user can act on. Both map to exit code 2 with one line on stderr (SPEC)."""


class FurnisegError(Exception):
    """Base class of the errors that are the user's to fix (bad input or bad config)."""

    exit_code = 2


class ConfigError(FurnisegError, ValueError):
    """A config key, value or plugin name is wrong; the message names the key and what is allowed."""


class InputError(FurnisegError, ValueError):
    """An input file is missing, unreadable or inconsistent; the message names the file."""


def interrupt_in(exc: BaseException) -> bool:
    """True when ``exc`` is, or was raised while handling, a KeyboardInterrupt. A Ctrl-C that
    lands inside compiled (numba) code surfaces as a SystemError ("... returned a result with
    an exception set") chained to the KeyboardInterrupt, not as the interrupt itself."""
    seen: set[int] = set()
    x: BaseException | None = exc
    while x is not None and id(x) not in seen:
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False
