"""Errors a user can act on: both map to exit code 2 with one line on stderr (docs/reference.md,
"Exit codes")."""

from __future__ import annotations


class FurnisegError(Exception):
    """Base class of the errors that are the user's to fix (bad input or bad config)."""

    exit_code = 2


class ConfigError(FurnisegError, ValueError):
    """A config key, value or plugin name is wrong; the message names the key and what is allowed."""


class InputError(FurnisegError, ValueError):
    """An input file is missing, unreadable or inconsistent; the message names the file."""
