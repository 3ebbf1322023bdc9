"""Errors that symosc reports to its users.

Every error a user can cause is an :class:`InputError` (CLI exit code 2) whose message is
one line naming the file, element or field at fault. A check or gain condition that does
not hold is not an error: the command reports it and exits with code 1 (``symosc.cli``).
"""


class SymoscError(Exception):
    """Base class of symosc's own errors; ``exit_code`` is what the CLI returns."""

    exit_code = 2


class InputError(SymoscError, ValueError):
    """Bad input: a missing or malformed file, an unknown name, an invalid field or value.

    Also a :class:`ValueError`, so API users' ``except ValueError`` catches it.
    """


#: Characters at which ``str.splitlines`` breaks a line, and their escapes.
_LINE_BREAKS = {ord(c): repr(c)[1:-1] for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"}


def one_line(message: str) -> str:
    """``message`` with its line breaks escaped (names from a user's files may hold them)."""
    return message.translate(_LINE_BREAKS)
