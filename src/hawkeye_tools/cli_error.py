"""The `hawkeye` command's user-facing failure, CliError, and the one-line form of an exception for its messages."""

from __future__ import annotations


class CliError(Exception):
    """A user-facing failure: printed as one line, exit 1."""


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__
