"""A lost database or a storage that cannot be written answers 503, not 500 (issue 19).

:func:`unavailable` tells whether an exception is such a failure and words it with a stable
code: ``database_unavailable`` for ``django.db`` ``OperationalError`` / ``InterfaceError``
(the server closed the connection, is restarting, refuses connections), and
``storage_unavailable`` for an ``OSError`` that says the media storage cannot take the write
(no space, quota, read-only file system, permission, I/O error). The API's exception handler
(``core.api.exception_handler``) answers ``{"detail", "code"}`` with 503 and
``Retry-After``; :class:`dynerr_web.core.middleware.ServiceUnavailableMiddleware` answers
the lab's 503 page to a browser (and the same JSON under ``/api/`` for what DRF does not
handle). Nothing of the request was kept: the transaction rolled back and the upload's
stored files are removed (``rawfiles.services.stored_files_guard``).
"""

from __future__ import annotations

import errno
import logging

from django.db import InterfaceError, OperationalError
from django.utils.translation import gettext as _

__all__ = ["RETRY_AFTER_S", "STORAGE_ERRNOS", "unavailable"]

log = logging.getLogger("dynerr.unavailable")

#: Seconds a client is asked to wait before it tries again (``Retry-After``).
RETRY_AFTER_S = 30

#: The ``errno`` values of a storage that cannot take a write (others stay a 500: a bug).
STORAGE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}
)


def unavailable(exc: BaseException) -> tuple[str, str] | None:
    """``(code, message)`` when `exc` is a database or storage outage, else None."""
    if isinstance(exc, (OperationalError, InterfaceError)):
        log.error("database unavailable: %s", exc)
        return "database_unavailable", _(
            "The database cannot be reached just now; nothing was saved. Try again in a minute."
        )
    if isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS:
        log.error("storage unavailable: %s", exc)
        return "storage_unavailable", _(
            "The file storage cannot take the files just now (full or read-only); nothing "
            "was saved. Try again later or tell the lab's administrator."
        )
    return None
