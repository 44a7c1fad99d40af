"""stored_files_guard: the files a block stored are removed when the block raises or its
transaction does not commit, and kept once it has committed (dynerr_web.rawfiles.services)."""

from __future__ import annotations

import hashlib

import pytest
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.db import transaction

from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import store_spooled, stored_files_guard
from dynerr_web.rawfiles.uploads import Spool
from tests.web import factories as F
from tests.web.conftest import media_files

LOG = b"t,x\n0,1\n1,2\n"


def _store(created: list[str], spool: Spool, content: bytes = LOG) -> RawFile:
    sp = spool.add(F.uploaded("log.csv", content))
    return store_spooled(sp, role=RawFile.Role.LOG, user=None, created=created)


@pytest.mark.django_db
def test_a_raising_block_leaves_no_file_and_no_row(media_root):
    with (
        Spool() as spool,
        pytest.raises(RuntimeError, match="refused"),
        stored_files_guard() as created,
    ):
        raw = _store(created, spool)
        # any other file of the block (a PDF, a calibration certificate) is listed too
        created.append(default_storage.save("other/cert.pdf", ContentFile(b"%PDF-1.7")))
        assert default_storage.exists(raw.file.name) and len(created) == 2
        raise RuntimeError("a later row refused")
    assert created and not any(default_storage.exists(name) for name in created)
    assert RawFile.objects.count() == 0 and media_files(media_root) == []


@pytest.mark.django_db(transaction=True)
def test_a_rolled_back_transaction_leaves_no_file(media_root):
    with Spool() as spool, stored_files_guard() as created:
        raw = _store(created, spool)
        assert default_storage.exists(raw.file.name)
        transaction.set_rollback(True)  # no exception: the transaction does not commit
    assert RawFile.objects.count() == 0
    assert created and not any(default_storage.exists(name) for name in created)
    assert media_files(media_root) == []


@pytest.mark.django_db(transaction=True)
def test_a_rolled_back_savepoint_inside_an_outer_transaction_leaves_no_file(media_root):
    with transaction.atomic():
        with Spool() as spool, stored_files_guard() as created:
            _store(created, spool)
            transaction.set_rollback(True)
        assert RawFile.objects.count() == 0
    assert created and media_files(media_root) == []


@pytest.mark.django_db(transaction=True)
def test_a_committed_block_keeps_its_file(media_root):
    with Spool() as spool, stored_files_guard() as created:
        raw = _store(created, spool)
    stored = RawFile.objects.get()
    assert stored.pk == raw.pk and created == [stored.file.name]
    with stored.file.open("rb") as fh:
        assert (
            hashlib.sha256(fh.read()).hexdigest()
            == stored.sha256
            == hashlib.sha256(LOG).hexdigest()
        )
    assert len(media_files(media_root)) == 1


@pytest.mark.django_db(transaction=True)
def test_a_file_stored_before_is_neither_stored_again_nor_removed(media_root):
    with Spool() as spool, stored_files_guard() as created:
        first = _store(created, spool)
    with Spool() as spool, pytest.raises(RuntimeError), stored_files_guard() as again:
        assert _store(again, spool) == first  # same content: the existing row
        raise RuntimeError("the second upload's transaction fails")
    assert again == []
    assert default_storage.exists(first.file.name) and RawFile.objects.count() == 1


@pytest.mark.django_db
def test_a_failed_block_keeps_a_file_a_committed_row_came_to_name(media_root):
    # Two uploads of the same bytes race: A writes the content-addressed file, B finds it with
    # these bytes and commits its row, then A fails (an Idempotency-Key's loser fails at its
    # INSERT only after the winner's COMMIT). A's cleanup must not take B's file.
    with Spool() as spool, pytest.raises(RuntimeError), stored_files_guard() as created_a:
        raw_a = _store(created_a, spool)
        name = raw_a.file.name
        parsed = (raw_a.summary.get("parsed") or {}).get("name")
        raise RuntimeError("A refused")
    assert created_a and not default_storage.exists(name)  # nobody else names it: removed
    with Spool() as spool:
        with stored_files_guard() as created_b:
            raw_b = _store(created_b, spool)  # B: committed, its file written anew
        assert default_storage.exists(raw_b.file.name)
        # A again, after B's COMMIT, with B's very names on its list
        with pytest.raises(RuntimeError), stored_files_guard() as created_a:
            created_a.extend([raw_b.file.name, *([parsed] if parsed else [])])
            raise RuntimeError("A refused")
    assert default_storage.exists(raw_b.file.name)
    assert RawFile.objects.count() == 1
