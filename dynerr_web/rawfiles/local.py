"""Reading a stored raw file where the analysis readers want it: at a local path."""

from __future__ import annotations

import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .models import RawFile

__all__ = ["raw_file_local_path", "raw_file_shown_path"]


@contextmanager
def raw_file_local_path(raw: RawFile):
    """A local path to a stored raw file (the storage's own path, or a temporary copy).

    Workers on other hosts read the same files through Django storage (S3 in production);
    the copy keeps the original file name so reader messages name it.
    """
    try:
        path = Path(raw.file.path)
    except (NotImplementedError, AttributeError, ValueError):
        path = None
    if path is not None and path.exists():
        yield path
        return
    tmp = Path(tempfile.mkdtemp(prefix="dynerr-raw-"))
    try:
        target = tmp / raw.original_name
        with raw.file.open("rb") as src, target.open("wb") as dst:
            shutil.copyfileobj(src, dst, 1024 * 1024)
        yield target
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def raw_file_shown_path(raw: RawFile) -> str:
    """The path messages name for ``raw``: its storage path, or its original name when the
    storage has no local paths."""
    try:
        return raw.file.path
    except (NotImplementedError, AttributeError, ValueError):
        return raw.original_name
