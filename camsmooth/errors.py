"""Errors that camsmooth reports to its users.

A :class:`CamsmoothError` is a user mistake or bad input: the command line prints its message
as one line and exits non-zero, without a traceback. Anything else escaping is a bug.
"""

from __future__ import annotations


def shown(value: object, limit: int = 40) -> str:
    """A user's value as a message quotes it, on one line and short: a number or text longer
    than ``limit`` characters keeps its ends (``'99999...(400 characters)...99999'``), and text
    with a line break, a control character or bytes that are not UTF-8 (a file name can hold
    all three) is quoted as Python's ``repr`` escapes it."""
    text = str(value)
    if not text.isprintable():
        text = repr(text)
    if len(text) > limit:
        keep = max(4, (limit - 20) // 2)
        text = f"{text[:keep]}...({len(text)} characters)...{text[-keep:]}"
    return text


def shown_path(path: object) -> str:
    """A file name as a message quotes it: as it is when it prints on one line, else as
    Python's ``repr`` escapes it (``'a\\nb.tum'``); never shortened (the user must find it)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


class CamsmoothError(Exception):
    """Bad input or an impossible request; the message is one line, fit for a user."""


class InputError(CamsmoothError):
    """Bad content in an input file, located as ``file:line: what is wrong``."""

    def __init__(self, message: str, path: object = None, line: int | None = None) -> None:
        where = ""
        if path is not None:
            name = shown_path(path)  # a newline in a file name must not split the message
            where = f"{name}:{line}: " if line is not None else f"{name}: "
        super().__init__(where + message)
        self.path = path
        self.line = line
