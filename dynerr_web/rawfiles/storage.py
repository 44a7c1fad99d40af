"""Writing a content-addressed file to storage under exactly its name, all or nothing.

Django's ``Storage.save`` gives a file another name when one exists (``get_available_name``
appends a suffix) and, on the file system, writes in place: a write that fails half-way
(``ENOSPC``, a read-only ``MEDIA_ROOT``) leaves a truncated file under the name, and the retry
is then stored as ``name_AbC123x`` next to the orphan. A raw file's and a parse cache's names
*are* their content (``raw/<sha>/<name>``, ``parsed-<key>.npz``), so :func:`save_exact`:

* stores under `name` or raises — never under another name;
* reuses a file already there when its bytes hash to the expected SHA-256, and removes one
  that does not (an orphan of an earlier failed write, a corrupt copy) before writing;
* removes whatever it wrote when the write fails, then re-raises the original ``OSError``.
"""

from __future__ import annotations

import hashlib
import logging

from django.core.files import File
from django.core.files.storage import Storage, default_storage

__all__ = ["save_exact", "stored_sha256"]

log = logging.getLogger(__name__)

_CHUNK = 1024 * 1024


def stored_sha256(name: str, storage: Storage | None = None) -> str | None:
    """SHA-256 of the stored file `name`, or None when it cannot be read."""
    storage = storage or default_storage
    h = hashlib.sha256()
    try:
        with storage.open(name, "rb") as fh:
            for chunk in iter(lambda: fh.read(_CHUNK), b""):
                h.update(chunk)
    except (OSError, ValueError):
        return None
    return h.hexdigest()


def _remove(storage: Storage, name: str) -> None:
    try:
        storage.delete(name)
    except OSError:  # the write's own error matters more than a leftover file
        log.warning("could not remove the partial file %s", name)


def save_exact(
    name: str, fh, *, sha256: str, created: list[str] | None, storage: Storage | None = None
) -> bool:
    """Store the open binary file `fh` (bytes hashing to `sha256`) under exactly `name`.

    Parameters
    ----------
    name : str
        The content-addressed storage name.
    fh : file
        The bytes, open for reading (from its start).
    sha256 : str
        Their SHA-256 (hex): a file already under `name` with these bytes is kept as it is.
    created : list of str or None
        :func:`~.services.stored_files_guard`'s list: `name` is appended when this call
        wrote a new file, so the guard removes it if the transaction does not commit. None
        when the file must stay whatever the transaction does (healing the copy of a
        committed row).

    Returns
    -------
    bool
        True when the bytes were written, False when the stored file already had them.

    Raises
    ------
    OSError
        The storage's own error (no space, read-only, …), after removing what was written.
    """
    storage = storage or default_storage
    if storage.exists(name):
        if stored_sha256(name, storage) == sha256:
            return False
        log.warning("%s in storage does not hash to %s: replaced", name, sha256)
        storage.delete(name)
    wrote: str | None = name
    try:
        got = storage.save(name, File(fh, name=name.rsplit("/", 1)[-1]))
        wrote = got
        if got != name:
            # Someone stored `name` between the check and the write: keep theirs when it
            # holds these bytes, never a second copy under a suffixed name.
            _remove(storage, got)
            wrote = None
            if stored_sha256(name, storage) != sha256:
                raise OSError(f"{name} was written concurrently with other bytes")
            return False
    except BaseException:
        if wrote is not None:
            _remove(storage, wrote)
        raise
    if created is not None:
        created.append(name)
    return True
