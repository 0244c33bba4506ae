"""Errors that camsmooth reports to its users.

A :class:`CamsmoothError` is a user mistake or bad input: the command line prints its message
as one line and exits non-zero, without a traceback. Anything else escaping is a bug.
"""

from __future__ import annotations


class CamsmoothError(Exception):
    """Bad input or an impossible request; the message is one line, fit for a user."""


class InputError(CamsmoothError):
    """Bad content in an input file, located as ``file:line: what is wrong``."""

    def __init__(self, message: str, path: object = None, line: int | None = None) -> None:
        where = ""
        if path is not None:
            where = f"{path}:{line}: " if line is not None else f"{path}: "
        super().__init__(where + message)
        self.path = path
        self.line = line
