"""The user-facing errors: what the CLI reports in one line, without a traceback, and the
one-line form of OS errors.

Every failure a user can fix derives from :class:`UserError`, and its message names the thing
and the fix. ``activeview`` catches only these and ``OSError``s (a full disk, a file in the
way), so any other exception is a bug and keeps its traceback.
"""

import errno


class UserError(Exception):
    """A failure the user can fix; the message says how."""


class ConfigError(UserError, ValueError):
    """A bad configuration key or argument value; the message names the key and the fix.

    Also a ``ValueError``, so library callers can catch bad values the usual way.
    """

_FIXES = {
    errno.ENOSPC: "no space left on its device: free some space or choose a path on another disk",
    errno.EDQUOT: "the disk quota is exceeded: free some space or choose a path on another disk",
    errno.EROFS: "it is on a read-only file system: choose a writable place",
    errno.EACCES: "permission denied: choose a writable place or fix its permissions",
    errno.EPERM: "operation not permitted: choose a writable place or fix its permissions",
    errno.EEXIST: "a file stands where a directory is needed: remove it or choose another path",
    errno.ENOTDIR: "a file stands where a directory is needed: remove it or choose another path",
    errno.EISDIR: "a directory stands where a file is needed: remove it or choose another path",
}


def describe_os_error(error: OSError, path: object = None) -> str:
    """One line for an OS error: the path, what happened and the usual fix."""
    where = path if path is not None else error.filename
    fix = _FIXES.get(error.errno)
    if fix is None:
        fix = (error.strerror or str(error)).splitlines()[0]
    return f"{where}: {fix}" if where is not None else fix
