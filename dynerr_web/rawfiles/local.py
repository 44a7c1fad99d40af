"""Reading a stored raw file where the analysis readers want it: at a local path."""

from __future__ import annotations

import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .models import RawFile

__all__ = ["raw_file_local_path", "raw_file_shown_path"]


@contextmanager
def raw_file_local_path(raw: RawFile, *, name: str | None = None):
    """A local path to a stored raw file (the storage's own path, or a temporary copy).

    Workers on other hosts read the same files through Django storage (S3 in production);
    the copy keeps the file's name so reader messages name it. `name` is the name the run
    or trial reading it gave it (its link, :class:`~.models.RawFileLink`): the same bytes
    may be stored under another upload's name, so the path then ends in `name` (a symbolic
    link to the stored file, or a copy).
    """
    shown = name or raw.original_name
    try:
        path = Path(raw.file.path)
    except (NotImplementedError, AttributeError, ValueError):
        path = None
    if path is not None and path.exists():
        if path.name == Path(shown).name:
            yield path
            return
        tmp = Path(tempfile.mkdtemp(prefix="dynerr-raw-"))
        try:
            target = tmp / Path(shown).name
            try:
                target.symlink_to(path)
            except OSError:
                shutil.copyfile(path, target)
            yield target
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return
    tmp = Path(tempfile.mkdtemp(prefix="dynerr-raw-"))
    try:
        target = tmp / Path(shown).name
        with raw.file.open("rb") as src, target.open("wb") as dst:
            shutil.copyfileobj(src, dst, 1024 * 1024)
        yield target
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def raw_file_shown_path(raw: RawFile, *, name: str | None = None) -> str:
    """The path messages name for ``raw``: its storage path, or its name when the storage
    has no local paths; with `name` (the reading run's or trial's name for it) the path
    ends in that name."""
    try:
        path = raw.file.path
    except (NotImplementedError, AttributeError, ValueError):
        return name or raw.original_name
    return str(Path(path).with_name(Path(name).name)) if name else path
