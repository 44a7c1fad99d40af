"""Storing raw files: a spooled upload becomes a :class:`~.models.RawFile`, and the files a
failed transaction stored are removed again (:func:`stored_files_guard`)."""

from __future__ import annotations

import datetime as dt
import logging
from contextlib import contextmanager

from django.core.exceptions import ValidationError
from django.core.files.storage import default_storage
from django.db import DatabaseError, InterfaceError, OperationalError, transaction
from django.db.models import Q
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core.audit import audit_context, audit_event

from . import parsecache
from .integrity import IntegrityFailure, VerifiedStream, check_raw_file
from .models import RawFile
from .storage import save_exact
from .uploads import Spool, Spooled

__all__ = [
    "delete_stored",
    "link_defaults",
    "raw_file_open",
    "raw_file_store",
    "refuse_same_file_twice",
    "store_spooled",
    "stored_files_guard",
    "sweep_orphan_files",
    "validate_role",
]

log = logging.getLogger(__name__)


def raw_file_store(*, uploaded, role: str, user) -> RawFile:
    """Keep an uploaded file byte for byte under a content-addressed name.

    The SHA-256 is computed while the upload streams to a temporary file; a file whose content
    is already stored is not stored twice (the existing :class:`RawFile` is returned).

    Raises
    ------
    ValidationError
        When the file is empty or larger than ``settings.DYNERR_MAX_UPLOAD_MB``.
    """
    validate_role(role)
    with Spool() as spool:
        sp = spool.add(uploaded)
        with stored_files_guard() as created, audit_context(actor=user):
            return store_spooled(sp, role=role, user=user, created=created)


def validate_role(role: str) -> None:
    """Refuse a file role :class:`RawFile.Role` does not name (ValidationError)."""
    if role not in RawFile.Role.values:
        raise ValidationError(
            _("Unknown file role %(role)s.") % {"role": role}, code="unknown_file_role"
        )


def link_defaults(sp: Spooled, *, role: str, user) -> dict:
    """The fields of an owner's link to the file stored from `sp` (``through_defaults`` of
    ``run.raw_files.add``): the name it was uploaded under *this time*, the role it plays for
    that owner, when and by whom. The :class:`RawFile` keeps the first upload's name and role;
    a run or a sea trial names its files by its links (:class:`~.models.RawFileLink`)."""
    validate_role(role)
    return {
        "role": role,
        "original_name": sp.name,
        "uploaded_at": timezone.now(),
        "uploaded_by": user if getattr(user, "pk", None) else None,
    }


def refuse_same_file_twice(raws: list[RawFile], *, fields: list[str]) -> None:
    """Refuse one owner's two files with the same bytes (ValidationError on the second field,
    code ``same_file_twice``): a device log that is also the bench log is the same file
    chosen twice."""
    seen: set[int] = set()
    for raw, field in zip(raws, fields, strict=False):
        if raw.pk in seen:
            raise ValidationError(
                {
                    field: ValidationError(
                        _(
                            "This file has the same content as the other file of this "
                            "upload: the same file was chosen twice."
                        ),
                        code="same_file_twice",
                    )
                }
            )
        seen.add(raw.pk)


def store_spooled(
    sp: Spooled,
    *,
    role: str,
    user,
    summary: dict | None = None,
    created: list[str],
    record=None,
    read_options: dict | None = None,
) -> RawFile:
    """Store a spooled file as a new :class:`RawFile` (or return the one with its content).

    `record`, the :class:`analysis.readers.LogRecord` the request parsed from it with
    `read_options`, is kept next to it for the worker (:mod:`.parsecache`, entry
    ``summary["parsed"]``); a file stored before keeps its own summary, and the worker parses
    it again. Each storage name written is appended to `created` (the list
    :func:`stored_files_guard` yields).
    """
    existing = RawFile.objects.filter(sha256=sp.sha256, size=sp.size).order_by("pk").first()
    if existing is not None:
        _heal(existing, sp, user=user)
        return existing
    summary = dict(summary or {})
    if record is not None:
        summary["parsed"] = parsecache.save_record(
            record, raw_sha256=sp.sha256, options=dict(read_options or {}), created=created
        )
    raw = RawFile(
        original_name=sp.name,
        size=sp.size,
        sha256=sp.sha256,
        role=role,
        uploaded_by=user if getattr(user, "pk", None) else None,
        summary=summary,
    )
    # under exactly its content-addressed name, all or nothing (storage.save_exact)
    name = raw.file.field.generate_filename(raw, sp.name)
    with sp.path.open("rb") as fh:
        save_exact(name, fh, sha256=sp.sha256, created=created)
    raw.file.name = name
    raw.full_clean(exclude=[] if raw.uploaded_by_id else ["uploaded_by"])
    raw.save()
    return raw


def _heal(raw: RawFile, sp: Spooled, *, user) -> None:
    """Dedup heals: when the stored copy of `raw` is missing or no longer hashes to its
    SHA-256 and an upload brings bytes that do, they are written back under its name (kept
    whatever the upload's transaction does: they are the committed row's) and the repair is
    an ``integrity_healed`` event of the file beside the ``integrity_failure`` one."""
    check = check_raw_file(raw)  # a failure is audited (once per code and hash)
    if check.ok:
        return
    assert raw.file.name is not None  # a stored raw file has its name
    with sp.path.open("rb") as fh:
        save_exact(raw.file.name, fh, sha256=raw.sha256, created=None)
    after = check_raw_file(raw, audit=False)
    if not after.ok:  # pragma: no cover - the storage changed it again at once
        raise IntegrityFailure(after)
    log.warning("raw file %s restored from an upload of the same bytes (%s)", raw.pk, check.code)
    audit_event(
        raw,
        "integrity_healed",
        actor=user if getattr(user, "pk", None) else None,
        code=check.code,
        expected=check.expected,
        actual=check.actual,
        name=sp.name,
    )


@contextmanager
def stored_files_guard(using: str | None = None):
    """One transaction that removes the files it stored if, and only if, it does not commit.

    Yields the list the caller appends each newly stored storage name to (what
    :func:`store_spooled` does; any other file written to storage in the block, a PDF, a
    calibration certificate, is appended the same way). The files are deleted when the block
    raises, when its transaction is rolled back without an exception
    (``transaction.set_rollback(True)``), or when the database refuses the COMMIT. When the
    COMMIT fails with the connection (``InterfaceError``/``OperationalError``: the
    acknowledgement of a COMMIT that succeeded may be what was lost) its outcome is unknown
    and the files are kept: the periodic sweep removes them if no row names them. Once the
    COMMIT has happened the files belong to committed rows and are never deleted, whatever
    happens next (a broker that cannot take the analysis message after the commit is handled by
    ``send_task_on_commit``, which does not raise). Inside an outer transaction (a test,
    ``ATOMIC_REQUESTS``) the block is a savepoint and "committed" means that outer COMMIT.

    Examples
    --------
    >>> with stored_files_guard() as created:            # doctest: +SKIP
    ...     raw = store_spooled(sp, role="log", user=u, created=created)
    ...     other_rows_that_may_refuse(raw)
    """
    created: list[str] = []
    committed = False
    rolled_back = False
    block_done = False
    conn = transaction.get_connection(using)
    outermost = not conn.in_atomic_block

    def _committed() -> None:
        nonlocal committed
        committed = True

    try:
        with transaction.atomic(using=using):
            # Registered first, so it runs before any other on-commit callback of the block.
            transaction.on_commit(_committed, using=using)
            try:
                yield created
            finally:
                # set_rollback(True) in the block: atomic rolls back on a normal exit.
                rolled_back = conn.needs_rollback
            block_done = True
    except BaseException as exc:
        if committed:  # an on-commit callback raised: the rows are committed, so are their files
            log.error("an error after COMMIT; the stored files %s are kept", created)
        elif block_done and outermost and not rolled_back and _outcome_unknown(exc):
            # The COMMIT itself failed with the connection (its acknowledgement may be what
            # was lost): the rows may well be committed, and deleting their files would
            # leave committed rows without their bytes. Keep them; an orphan, if the COMMIT
            # did not happen, is what the periodic sweep removes.
            log.error(
                "the COMMIT's outcome is unknown (%s: %s); the stored files %s are kept for "
                "the sweep to reconcile",
                type(exc).__name__,
                exc,
                created,
            )
        else:
            delete_stored(created)
        raise
    if rolled_back and not committed:
        delete_stored(created)


def _outcome_unknown(exc: BaseException) -> bool:
    """Whether an error raised by COMMIT leaves its outcome unknown: the connection failed
    (``InterfaceError``, ``OperationalError``), as opposed to the database refusing the
    transaction (``IntegrityError`` from a deferred constraint, …), which rolls it back."""
    return isinstance(exc, (InterfaceError, OperationalError))


def delete_stored(names: list[str]) -> None:
    """Remove stored files (what a transaction that did not commit had written).

    A content-addressed name may meanwhile be a committed row's: two uploads of the same bytes
    race, the first writes the file, the second finds it with these bytes and commits its
    row, then the first rolls back (an Idempotency-Key's loser waits for the winner's COMMIT
    at its INSERT). Such a file is kept: it is the committed raw file or parsed cache."""
    for name in names:
        if _committed_row_names(name):
            log.info("%s is a committed row's file (a concurrent upload of its bytes): kept", name)
            continue
        try:
            default_storage.delete(name)
        except OSError:  # the original error matters more than a leftover file
            log.warning("could not remove %s after a failed upload", name)


def _committed_row_names(name: str) -> bool:
    """Whether a committed raw file row stores its bytes or its parsed cache under `name`
    (False when the database cannot say: the file is then removed, as before)."""
    try:
        return RawFile.objects.filter(Q(file=name) | Q(summary__parsed__name=name)).exists()
    except DatabaseError:  # e.g. inside an outer transaction that must roll back
        return False


def _stored_names(storage, folder: str):
    dirs, files = storage.listdir(folder)
    for f in files:
        yield f"{folder}/{f}"
    for d in dirs:
        yield from _stored_names(storage, f"{folder}/{d}")


def sweep_orphan_files(*, older_than_s: float = 24 * 3600, dry_run: bool = False) -> list[str]:
    """Remove stored files under ``raw/`` that no raw-file row names (neither as its file nor
    as its parse cache) and that are older than `older_than_s`: what a transaction whose
    COMMIT had an unknown outcome and did not in fact commit left (:func:`stored_files_guard`
    keeps its files then), or a crash between a write and its cleanup. Younger files may
    belong to a transaction still open, and are left. Returns the names removed (or, with
    `dry_run`, that would be)."""
    storage = default_storage
    try:
        names = list(_stored_names(storage, "raw"))
    except (FileNotFoundError, NotADirectoryError):
        return []
    known: set[str] = set()
    for name, summary in RawFile.objects.values_list("file", "summary").iterator():
        known.add(name)
        parsed = (summary or {}).get("parsed")
        if isinstance(parsed, dict) and parsed.get("name"):
            known.add(parsed["name"])
    cutoff = timezone.now() - dt.timedelta(seconds=float(older_than_s))
    removed = []
    for name in names:
        if name in known:
            continue
        try:
            if storage.get_modified_time(name) > cutoff:
                continue
        except (NotImplementedError, OSError):
            continue  # no age known: never removed
        if not dry_run:
            storage.delete(name)
            log.warning("removed orphan stored file %s (no raw-file row names it)", name)
        removed.append(name)
    return removed


def raw_file_open(*, raw_file: RawFile, user, via: str = "web"):
    """Open a stored raw file for download and record who took it in the audit trail.

    The stored bytes are hashed first and again while they are served
    (:class:`~.integrity.VerifiedStream`, an iterable of byte chunks): a file that no longer
    hashes to ``raw_file.sha256`` is refused and the failure audited. The caller checks the
    role.

    Raises
    ------
    IntegrityFailure
        Code ``raw_file_hash_mismatch`` or ``raw_file_missing``.
    """
    check = check_raw_file(raw_file)
    if not check.ok:
        raise IntegrityFailure(check)
    fh = raw_file.file.open("rb")
    audit_event(raw_file, "download", actor=user, via=via, sha256=raw_file.sha256)
    return VerifiedStream(raw_file, fh)
