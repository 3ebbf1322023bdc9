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
