"""Spooling of uploaded logs: streamed to a private temporary folder under their own names.

The analysis readers take paths and name the file in their messages, so an upload is written
to ``<tmpdir>/<original name>`` while its SHA-256 and size are computed chunk by chunk; nothing
reaches Django storage until the reader has accepted the file.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from django.conf import settings
from django.core.exceptions import SuspiciousFileOperation, ValidationError
from django.utils.text import get_valid_filename
from django.utils.translation import gettext as _

__all__ = ["Spool", "Spooled", "max_request_bytes", "max_upload_bytes", "max_zip_members"]

_CHUNK = 1024 * 1024
# Only these decompress in bounded memory: zipfile hands bzip2 and LZMA a whole compressed
# chunk at once, so a small member could expand to gigabytes before any size check runs.
_ZIP_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)


def max_upload_bytes() -> int:
    """Largest accepted file, bytes (``settings.DYNERR_MAX_UPLOAD_MB`` MiB)."""
    return int(settings.DYNERR_MAX_UPLOAD_MB) * 1024 * 1024


def max_request_bytes() -> int:
    """Most bytes the archives of one spool may unpack to (``DYNERR_MAX_REQUEST_MB`` MiB)."""
    return int(settings.DYNERR_MAX_REQUEST_MB) * 1024 * 1024


def max_zip_members() -> int:
    """Most files one archive may hold (``settings.DATA_UPLOAD_MAX_NUMBER_FILES``)."""
    return int(getattr(settings, "DATA_UPLOAD_MAX_NUMBER_FILES", None) or 200)


@dataclass(frozen=True)
class Spooled:
    """One spooled file: local path, the name the user gave it, size (bytes), SHA-256 (hex)."""

    path: Path
    name: str
    size: int
    sha256: str


class Spool:
    """A temporary folder that holds spooled uploads; removed on exit (``with Spool() as s``)."""

    def __init__(self) -> None:
        self._dir: Path | None = None
        self._n = 0
        # Bytes unpacked from archives so far: many small zips must not fill the disk.
        self._unpacked = 0

    def __enter__(self) -> Spool:
        self._dir = Path(tempfile.mkdtemp(prefix="dynerr-upload-"))
        return self

    def __exit__(self, *exc) -> None:
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    def _target(self, name: str) -> Path:
        assert self._dir is not None, "use Spool as a context manager"
        self._n += 1
        # One sub-folder per file keeps the user's name intact even when two files share it.
        sub = self._dir / f"{self._n:04d}"
        sub.mkdir()
        return sub / safe_name(name)

    def add(self, uploaded) -> Spooled:
        """Stream an uploaded file (anything with ``.name`` and ``.chunks()`` or ``.read()``)."""
        name = safe_name(getattr(uploaded, "name", "") or "upload")
        if hasattr(uploaded, "seek"):
            uploaded.seek(0)
        chunks = uploaded.chunks(_CHUNK) if hasattr(uploaded, "chunks") else _read_chunks(uploaded)
        spooled = self._write(name, chunks)
        if hasattr(uploaded, "seek"):
            uploaded.seek(0)
        return spooled

    def add_path(self, path: str | Path, name: str | None = None) -> Spooled:
        """Spool a local file (demo data, the CLI, tests)."""
        path = Path(path)
        with path.open("rb") as fh:
            return self._write(name or path.name, _read_chunks(fh))

    def add_zip(self, spooled: Spooled) -> list[Spooled]:
        """The members of a spooled zip archive, each spooled in turn (folders flattened).

        Raises
        ------
        ValidationError
            When the archive is damaged, encrypted, empty, nested (a zip inside), holds more
            than :func:`max_zip_members` files, uses a compression other than stored or
            deflate, or a member (or all of them together) is larger than the upload limit.
        """
        try:
            archive = zipfile.ZipFile(spooled.path)
        except zipfile.BadZipFile as exc:
            raise ValidationError(
                _("%(name)s: not a readable zip archive (%(err)s).")
                % {"name": spooled.name, "err": exc},
                code="archive_unreadable",
            ) from None
        out: list[Spooled] = []
        total = 0
        with archive:
            members = [i for i in archive.infolist() if not _skipped(i)]
            if len(members) > max_zip_members():
                raise ValidationError(
                    _("%(name)s: the archive holds %(n)d files; at most %(max)d are accepted.")
                    % {"name": spooled.name, "n": len(members), "max": max_zip_members()},
                    code="archive_too_many_files",
                )
            for info in members:
                member = PurePosixPath(info.filename)
                if member.suffix.lower() == ".zip":
                    raise ValidationError(
                        _(
                            "%(name)s: %(member)s is an archive inside the "
                            "archive; put the logs in one zip."
                        )
                        % {"name": spooled.name, "member": member.name},
                        code="archive_nested",
                    )
                if info.compress_type not in _ZIP_METHODS or info.flag_bits & 0x1:
                    raise ValidationError(
                        _(
                            "%(name)s: %(member)s is encrypted or compressed "
                            "with a method other than deflate; re-create the "
                            "archive with ordinary zip compression."
                        )
                        % {"name": spooled.name, "member": member.name},
                        code="archive_member_unsupported",
                    )
                # Declared sizes bound what zipfile will return (it stops at file_size).
                total += info.file_size
                if total > max_upload_bytes():
                    raise ValidationError(
                        _("%(name)s: the archive unpacks to more than %(mb)s MB.")
                        % {"name": spooled.name, "mb": settings.DYNERR_MAX_UPLOAD_MB},
                        code="archive_too_large",
                    )
                self._unpacked += info.file_size
                if self._unpacked > max_request_bytes():
                    raise ValidationError(
                        _(
                            "%(name)s: the archives of this upload unpack to "
                            "more than %(mb)s MB in all."
                        )
                        % {"name": spooled.name, "mb": settings.DYNERR_MAX_REQUEST_MB},
                        code="archives_too_large",
                    )
                try:
                    with archive.open(info) as fh:
                        # The name becomes RawFile.original_name: no folders, no odd characters.
                        out.append(self._write(safe_name(member.name), _read_chunks(fh)))
                except (
                    zipfile.BadZipFile,
                    zlib.error,
                    EOFError,
                    RuntimeError,
                    NotImplementedError,
                ) as exc:
                    raise ValidationError(
                        _("%(name)s: %(member)s cannot be unpacked (%(err)s).")
                        % {"name": spooled.name, "member": member.name, "err": exc},
                        code="archive_member_unreadable",
                    ) from None
        if not out:
            raise ValidationError(
                _("%(name)s: the archive holds no files.") % {"name": spooled.name},
                code="archive_empty",
            )
        return out

    def _write(self, name: str, chunks) -> Spooled:
        target = self._target(name)
        digest = hashlib.sha256()
        size = 0
        limit = max_upload_bytes()
        with target.open("wb") as out:
            for chunk in chunks:
                size += len(chunk)
                if size > limit:
                    raise ValidationError(
                        _("%(name)s: larger than the %(mb)s MB upload limit.")
                        % {"name": name, "mb": settings.DYNERR_MAX_UPLOAD_MB},
                        code="file_too_large",
                    )
                digest.update(chunk)
                out.write(chunk)
        if size == 0:
            raise ValidationError(
                _("%(name)s: the file is empty.") % {"name": name}, code="upload_empty"
            )
        return Spooled(path=target, name=name, size=size, sha256=digest.hexdigest())


def safe_name(name: str) -> str:
    """The base name of an upload, made safe for storage (no folders, no odd characters)."""
    base = PurePosixPath(str(name).replace("\\", "/")).name or "upload"
    try:
        return get_valid_filename(base)[:200]
    except SuspiciousFileOperation:  # a name made only of dots or odd characters
        return "upload"


def _skipped(info: zipfile.ZipInfo) -> bool:
    """Folders and the metadata archivers add (``.DS_Store``, ``__MACOSX/``) are not logs."""
    member = PurePosixPath(info.filename)
    return info.is_dir() or member.name.startswith(".") or "__MACOSX" in member.parts


def _read_chunks(fh):
    while True:
        chunk = fh.read(_CHUNK)
        if not chunk:
            return
        yield chunk
