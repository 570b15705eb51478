"""The user-facing errors: what the CLI reports in one line, without a traceback.

Every failure a user can fix derives from :class:`UserError`, and its message names the thing
and the fix. ``activeview`` catches only these, so any other exception is a bug and keeps its
traceback.
"""


class UserError(Exception):
    """A failure the user can fix; the message says how."""


class ConfigError(UserError, ValueError):
    """A bad configuration key or argument value; the message names the key and the fix.

    Also a ``ValueError``, so library callers can catch bad values the usual way.
    """
