"""A failed write leaves nothing behind and a retry is stored under its own name (issue 19
item 4/5); dedup heals a missing or corrupt copy (item 6); a rejected parse cache is an audit
event; an ambiguous COMMIT keeps the files (dynerr_web.rawfiles.storage / services)."""

from __future__ import annotations

import errno
import hashlib
import io
from pathlib import Path

import pytest
from django.core.files.storage import FileSystemStorage, default_storage
from django.db import IntegrityError, OperationalError, connection

from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles import parsecache
from dynerr_web.rawfiles.integrity import check_raw_file
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import raw_file_store, store_spooled, stored_files_guard
from dynerr_web.rawfiles.uploads import Spool
from dynerr_web.testing.benchruns import services as run_services
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.web import factories as F

LOG = b"t,x\n" + b"".join(f"{i},{i % 7}\n".encode() for i in range(5000))
SHA = hashlib.sha256(LOG).hexdigest()
RAW_NAME = f"raw/{SHA[:2]}/{SHA}/log.csv"


def _all_files(root: Path) -> list[Path]:
    return sorted(p for p in Path(root).rglob("*") if p.is_file())


def _fail_writes(monkeypatch, *, when=lambda name: True, exc=None, partial=True):
    """FileSystemStorage._save writes part of the bytes under the name, then fails."""
    real = FileSystemStorage._save
    failures: list[str] = []

    def _save(self, name, content):
        if not when(name):
            return real(self, name, content)
        failures.append(name)
        if partial:
            path = Path(self.path(name))
            path.parent.mkdir(parents=True, exist_ok=True)
            data = content.read()
            path.write_bytes(data[: max(1, len(data) // 2)])  # truncated, as on a full disk
        raise exc or OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(FileSystemStorage, "_save", _save)
    return failures


def _events(event: str, raw: RawFile) -> list[AuditEntry]:
    return list(
        AuditEntry.objects.filter(
            model=RawFile.audit_label, object_pk=str(raw.pk), changes__event=event
        )
    )


# ---- a failed write leaves nothing; the retry has its name ------------------------------------


@pytest.mark.django_db
@pytest.mark.parametrize(
    "exc,partial",
    [
        (OSError(errno.ENOSPC, "No space left on device"), True),
        (PermissionError(errno.EROFS, "Read-only file system"), False),
    ],
)
def test_a_failed_raw_file_write_leaves_no_file_and_the_retry_keeps_its_name(
    media_root, monkeypatch, exc, partial
):
    failures = _fail_writes(monkeypatch, exc=exc, partial=partial)
    with pytest.raises(OSError) as info:
        raw_file_store(uploaded=F.uploaded("log.csv", LOG), role="log", user=None)
    assert info.value is exc  # the storage's own error, re-raised after the cleanup
    assert failures == [RAW_NAME]
    assert _all_files(media_root) == [] and RawFile.objects.count() == 0
    monkeypatch.undo()
    raw = raw_file_store(uploaded=F.uploaded("log.csv", LOG), role="log", user=None)
    assert raw.file.name == RAW_NAME  # not log_AbC123x.csv next to an orphan
    assert check_raw_file(raw).ok and _all_files(media_root) == [media_root / RAW_NAME]


@pytest.mark.django_db
def test_an_orphan_under_the_name_never_mangles_it(media_root):
    # a truncated file left under the content-addressed name (by a crash, an old release)
    default_storage.save(RAW_NAME, io.BytesIO(LOG[:100]))
    raw = raw_file_store(uploaded=F.uploaded("log.csv", LOG), role="log", user=None)
    assert raw.file.name == RAW_NAME and check_raw_file(raw).ok
    assert _all_files(media_root) == [media_root / RAW_NAME]


@pytest.fixture
def program():
    return F.make_program()


@pytest.mark.django_db
@pytest.mark.parametrize("failing", ["npz", "raw"])
def test_a_failed_write_removes_the_parse_cache_too(program, media_root, monkeypatch, failing):
    sim = F.simulated_run(program=program)
    failures = _fail_writes(
        monkeypatch, when=lambda name: name.endswith(".npz") == (failing == "npz")
    )
    with pytest.raises(OSError) as info:
        F.make_run(program=program, sim=sim)
    assert info.value.errno == errno.ENOSPC and len(failures) == 1
    # neither the truncated file nor the parse cache written before it is left
    assert _all_files(media_root) == []
    assert BenchRun.objects.count() == 0 and RawFile.objects.count() == 0
    monkeypatch.undo()
    run, _ = F.make_run(program=program, sim=sim)
    raw = run.raw_files.get()
    entry = raw.summary["parsed"]
    key = parsecache.cache_key(raw.sha256, {"max_gap_s": None})
    assert entry["name"] == f"raw/{raw.sha256[:2]}/{raw.sha256}/parsed-{key}.npz"
    assert raw.file.name == f"raw/{raw.sha256[:2]}/{raw.sha256}/{run.file_links.get().name}"
    assert sorted(p.relative_to(media_root).as_posix() for p in _all_files(media_root)) == sorted(
        [raw.file.name, entry["name"]]
    )
    with default_storage.open(entry["name"], "rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == entry["sha256"]


# ---- dedup heals a missing or corrupt copy ----------------------------------------------------


def _damage(raw: RawFile, how: str) -> None:
    if how == "missing":
        default_storage.delete(raw.file.name)
    else:
        default_storage.delete(raw.file.name)
        default_storage.save(raw.file.name, io.BytesIO(LOG.replace(b"3", b"4")))
    assert not check_raw_file(raw, audit=False).ok


@pytest.mark.django_db
@pytest.mark.parametrize(
    "how,code", [("missing", "raw_file_missing"), ("corrupt", "raw_file_hash_mismatch")]
)
def test_a_re_upload_heals_the_stored_copy_and_says_so_in_the_trail(media_root, how, code):
    raw = raw_file_store(uploaded=F.uploaded("log.csv", LOG), role="log", user=None)
    _damage(raw, how)
    again = raw_file_store(uploaded=F.uploaded("copy.csv", LOG), role="log", user=None)
    assert again.pk == raw.pk and again.file.name == raw.file.name
    assert check_raw_file(raw, audit=False).ok
    with default_storage.open(raw.file.name, "rb") as fh:
        assert fh.read() == LOG
    healed = _events("integrity_healed", raw)
    assert len(healed) == 1 and healed[0].changes["code"] == code
    assert healed[0].changes["name"] == "copy.csv"
    assert [e.changes["code"] for e in _events("integrity_failure", raw)] == [code]


@pytest.mark.django_db(transaction=True)
def test_the_healed_copy_stays_when_the_uploads_transaction_fails(media_root):
    raw = raw_file_store(uploaded=F.uploaded("log.csv", LOG), role="log", user=None)
    _damage(raw, "missing")
    with (
        Spool() as spool,
        pytest.raises(RuntimeError),
        stored_files_guard() as created,
    ):
        sp = spool.add(F.uploaded("log.csv", LOG))
        assert store_spooled(sp, role="log", user=None, created=created).pk == raw.pk
        raise RuntimeError("a later row refused")
    assert created == []  # the healed file is the committed row's, not the failed upload's
    assert check_raw_file(raw, audit=False).ok


# ---- a rejected parse cache is an audit event -------------------------------------------------


@pytest.mark.django_db
@pytest.mark.parametrize(
    "damage,code", [("tamper", "parse_cache_hash_mismatch"), ("delete", "parse_cache_unusable")]
)
def test_a_swapped_or_missing_parse_cache_is_audited(program, media_root, damage, code):
    run, _ = F.make_run(program=program)
    raw = run.raw_files.get()
    entry = raw.summary["parsed"]
    if damage == "tamper":
        with default_storage.open(entry["name"], "rb") as fh:
            body = bytearray(fh.read())
        body[len(body) // 2] ^= 0xFF
        default_storage.delete(entry["name"])
        default_storage.save(entry["name"], io.BytesIO(bytes(body)))
    else:
        default_storage.delete(entry["name"])
    run = run_services.bench_run_analyse(run_id=run.pk)
    assert run.status == Status.DONE, run.error  # re-parsed from the raw bytes
    events = _events("parse_cache_rejected", raw)
    assert [e.changes["code"] for e in events] == [code]
    assert events[0].changes["name"] == entry["name"]


# ---- the COMMIT's outcome ---------------------------------------------------------------------


@pytest.mark.django_db(transaction=True)
def test_a_commit_whose_acknowledgement_is_lost_keeps_the_files(media_root, monkeypatch):
    real = connection._commit

    def commit_then_lose_the_answer():
        real()  # the database committed …
        raise OperationalError("server closed the connection unexpectedly")  # … the ack is lost

    monkeypatch.setattr(connection, "_commit", commit_then_lose_the_answer)
    with Spool() as spool, pytest.raises(OperationalError), stored_files_guard() as created:
        sp = spool.add(F.uploaded("log.csv", LOG))
        store_spooled(sp, role="log", user=None, created=created)
    monkeypatch.undo()
    raw = RawFile.objects.get()  # committed
    assert created == [RAW_NAME] and check_raw_file(raw, audit=False).ok


@pytest.mark.django_db(transaction=True)
def test_a_commit_the_database_refuses_removes_the_files(media_root, monkeypatch):
    def refuse():
        raise IntegrityError("deferred constraint violated")

    monkeypatch.setattr(connection, "_commit", refuse)
    with Spool() as spool, pytest.raises(IntegrityError), stored_files_guard() as created:
        sp = spool.add(F.uploaded("log.csv", LOG))
        store_spooled(sp, role="log", user=None, created=created)
    monkeypatch.undo()
    assert RawFile.objects.count() == 0
    assert created == [RAW_NAME] and _all_files(media_root) == []


@pytest.mark.django_db(transaction=True)
def test_the_sweep_removes_an_old_orphan_of_an_uncommitted_commit_and_keeps_named_files(
    media_root, monkeypatch
):
    import os
    import time

    from django.core.management import call_command

    # the COMMIT "fails with the connection" without committing: the files are kept …
    def lose_the_commit():
        connection._rollback()  # the database did not commit …
        raise OperationalError("server closed the connection unexpectedly")

    monkeypatch.setattr(connection, "_commit", lose_the_commit)
    with Spool() as spool, pytest.raises(OperationalError), stored_files_guard() as created:
        sp = spool.add(F.uploaded("log.csv", LOG))
        store_spooled(sp, role="log", user=None, created=created)
    monkeypatch.undo()
    assert RawFile.objects.count() == 0 and _all_files(media_root) == [media_root / RAW_NAME]
    kept = raw_file_store(uploaded=F.uploaded("other.csv", b"t,x\n0,9\n"), role="log", user=None)
    # … a young orphan may be an open transaction's: left
    assert call_command("sweep_orphan_files") is None
    assert (media_root / RAW_NAME).exists()
    old = time.time() - 2 * 24 * 3600
    for p in _all_files(media_root):
        os.utime(p, (old, old))
    call_command("sweep_orphan_files")
    assert _all_files(media_root) == [media_root / kept.file.name]
