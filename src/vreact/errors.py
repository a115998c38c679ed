"""The errors a user can cause, kept apart from bugs.

Raise these where an input is checked, with a message that names the flag, value or file
and says how to fix it. The ``vreact`` CLI prints them on one line and exits with status 2;
any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations


class UsageError(ValueError):
    """Wrong user input: a flag value, a path, a damaged or mismatched file.

    Also a ``ValueError``, so code that catches ``ValueError`` keeps working.
    """


class MissingExtraError(ImportError, UsageError):
    """An optional dependency (a ``vreact[...]`` extra) is not installed; the message
    names the extra to install."""
