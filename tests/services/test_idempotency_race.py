"""Two uploads with one Idempotency-Key at the same moment, on PostgreSQL: one run, one file.

The loser meets the winner's key at its INSERT (the unique constraint waits for the winner's
COMMIT), rolls back, deletes the file it stored and returns the winner's run.
"""

from __future__ import annotations

import threading

import pytest
from django.db import connection

from dynerr_web.core import idempotency
from dynerr_web.core.models import IdempotencyKey
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.services


def test_two_concurrent_posts_with_one_key_make_one_run(postgres, monkeypatch, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    monkeypatch.setattr(services.create, "send_task_on_commit", lambda *a: None)  # no worker here
    program = F.make_program()
    device, user = F.make_device(), F.make_user()
    sim = F.simulated_run(program=program)
    uploads = [F.simulated_csv(sim) for _ in range(2)]
    conflicts: list[str] = []
    claim = idempotency.claim

    def counting_claim(**kw):
        try:
            claim(**kw)
        except idempotency.IdempotencyConflict:
            conflicts.append(kw["key"])
            raise

    monkeypatch.setattr(idempotency, "claim", counting_claim)
    barrier = threading.Barrier(2)
    got: list[int] = []
    errors: list[BaseException] = []

    def post(upload):
        try:
            barrier.wait(timeout=300)
            run = services.bench_run_create(
                device=device,
                bench=program.bench,
                operator=user,
                log=upload,
                program=program,
                idempotency_key="one-key",
            )
            got.append(run.pk)
        except BaseException as exc:  # reported below, in the test's thread
            errors.append(exc)
        finally:
            connection.close()

    threads = [threading.Thread(target=post, args=(u,)) for u in uploads]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not errors, errors
    assert len(got) == 2 and got[0] == got[1]
    assert BenchRun.objects.count() == 1 and IdempotencyKey.objects.count() == 1
    assert RawFile.objects.count() == 1
    assert len(media_files(settings.MEDIA_ROOT)) == 1
    print(f"{len(conflicts)} request(s) met the other's key at the INSERT")
