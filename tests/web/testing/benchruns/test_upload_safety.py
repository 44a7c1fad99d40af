"""Uploads that cannot lose data: a broker that refuses the analysis message after the COMMIT
leaves the committed rows, the stored file, a 201 and a queued run the sweep sends again."""

from __future__ import annotations

import datetime as dt
import hashlib

import pytest
from django.db import transaction
from django.utils import timezone
from kombu.exceptions import OperationalError as BrokerError
from rest_framework.test import APIClient

from dynerr_web import celery_app
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.testing.benchruns import services, tasks
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries, Status
from dynerr_web.testing.seatrials import services as ref_services
from dynerr_web.testing.seatrials import tasks as ref_tasks
from dynerr_web.testing.seatrials.models import SeaTrialReference
from tests.web import factories as F
from tests.web.conftest import media_files
from tests.web.testing.benchruns.test_deterministic_series import _harmonic

pytestmark = pytest.mark.django_db


@pytest.fixture
def broker_down(monkeypatch):
    """Every task send fails the way kombu fails when Redis is unreachable (not eager: a real
    broker would be involved). Returns the list of attempted sends."""
    attempts: list[tuple[str, int]] = []

    def refuse(task_name):
        def delay(obj_id):
            attempts.append((task_name, obj_id))
            raise BrokerError("Error 111 connecting to 127.0.0.1:6399. Connection refused.")

        return delay

    saved = celery_app.conf.task_always_eager
    celery_app.conf.task_always_eager = False
    monkeypatch.setattr(tasks.analyse_run, "delay", refuse("analyse_run"))
    monkeypatch.setattr(tasks.analyse_series, "delay", refuse("analyse_series"))
    monkeypatch.setattr(ref_tasks.analyse_sea_trial, "delay", refuse("analyse_sea_trial"))
    yield attempts
    celery_app.conf.task_always_eager = saved


def test_a_failed_send_after_commit_keeps_the_file_and_the_queued_run(
    broker_down, media_root, django_capture_on_commit_callbacks
):
    program = F.make_program()
    sim = F.simulated_run(program=program)
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    assert broker_down == [("analyse_run", run.pk)]
    run.refresh_from_db()
    assert run.status == Status.QUEUED and run.error == ""
    raw = run.raw_files.get()
    # Truth: the bytes on disk hash to the SHA-256 recorded on the committed row.
    with raw.file.open("rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == raw.sha256
    assert len(media_files(media_root)) == 1


def test_the_api_answers_201_when_the_broker_is_down(
    broker_down, media_root, django_capture_on_commit_callbacks
):
    api = APIClient()
    api.force_authenticate(F.make_user())
    program = F.make_program(duration_s=300)
    device = F.make_device()
    sim = F.simulated_run(program=program)
    with django_capture_on_commit_callbacks(execute=True):
        resp = api.post(
            "/api/v1/bench-runs/",
            {
                "device": device.serial,
                "bench": program.bench.code,
                "program": program.code,
                "method": "spectral",
                "log": F.simulated_csv(sim),
            },
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    body = resp.json()
    assert body["status"] == "queued"
    assert BenchRun.objects.get(pk=body["id"]).raw_files.count() == 1
    assert len(media_files(media_root)) == 1


def test_the_sweep_sends_a_run_whose_message_never_left_once_the_broker_is_back(
    broker_down, monkeypatch, django_capture_on_commit_callbacks
):
    program = F.make_program()
    sim = F.simulated_run(program=program)
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    BenchRun.objects.filter(pk=run.pk).update(queued_at=timezone.now() - dt.timedelta(minutes=5))
    monkeypatch.undo()  # the broker is back (eager here)
    celery_app.conf.task_always_eager = True
    with django_capture_on_commit_callbacks(execute=True):
        assert services.bench_run_requeue_stale() == 1
    run.refresh_from_db()
    assert run.status == Status.DONE and run.attempts == 1
    # Reference: the simulator's analytic σ.
    assert run.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)


def test_a_series_keeps_its_files_when_the_send_fails(
    broker_down, media_root, django_capture_on_commit_callbacks
):
    uploads = []
    for amp, per in ((2.0, 5.0), (5.0, 3.0)):
        name = f"A{amp:g}_T{per:g}.csv"
        uploads.append(F.uploaded(name, _harmonic(amp, per, name)[1]))
    with django_capture_on_commit_callbacks(execute=True):
        series = services.deterministic_series_create(
            device=F.make_device(), bench=F.make_bench(), operator=F.make_user(), files=uploads
        )
    assert broker_down == [("analyse_series", series.pk)]
    assert DeterministicSeries.objects.get(pk=series.pk).status == Status.QUEUED
    assert RawFile.objects.count() == 2 and len(media_files(media_root)) == 2


def test_a_sea_trial_keeps_its_files_when_the_send_fails(
    broker_down, media_root, real_data, django_capture_on_commit_callbacks
):
    gyro, seapath = (
        real_data / "openrvdas-nbp1406" / n
        for n in ("NBP1406_gyr1-2014-08-01.log", "NBP1406_s330-2014-08-01.log")
    )
    with django_capture_on_commit_callbacks(execute=True):
        ref = ref_services.sea_trial_create(
            name="NBP1406",
            device_model=F.make_device_model(kind="gyrocompass"),
            vessel="RVIB N.B. Palmer",
            axis="yaw",
            reference_instrument="Seapath 330",
            trial_date=dt.date(2014, 8, 1),
            reference_log=F.uploaded(seapath.name, seapath.read_bytes()),
            device_log=F.uploaded(gyro.name, gyro.read_bytes()),
            user=F.make_user(),
        )
    assert broker_down == [("analyse_sea_trial", ref.pk)]
    assert SeaTrialReference.objects.get(pk=ref.pk).status == Status.QUEUED
    assert len(media_files(media_root)) == 2


def test_an_error_before_commit_still_removes_what_it_stored(media_root):
    program = F.make_program()
    sim = F.simulated_run(program=program)
    operator = F.make_user()

    with pytest.raises(RuntimeError, match="after the rows"), stored_files_guard() as created:
        sp_run, _ = F.make_run(program=program, sim=sim, operator=operator)
        assert media_files(media_root)
        for r in sp_run.raw_files.all():  # each raw file and its parsed cache (parsecache)
            created.extend(
                [r.file.name, *([r.summary["parsed"]["name"]] if "parsed" in r.summary else [])]
            )
        raise RuntimeError("a failure after the rows, before the COMMIT")
    # Truth: the rows were rolled back, so nothing may be left on disk.
    assert RawFile.objects.count() == 0 and media_files(media_root) == []


def test_files_are_kept_once_their_rows_are_committed(media_root):
    program = F.make_program()
    sim = F.simulated_run(program=program)
    with pytest.raises(RuntimeError), transaction.atomic():
        with stored_files_guard() as created:
            run, _ = F.make_run(program=program, sim=sim)
            created.extend(r.file.name for r in run.raw_files.all())
        raise RuntimeError("the outer transaction fails after the guard's block")
    # The guard's block ended without error: it deletes nothing (the rows of an outer
    # transaction that rolls back leave an orphan file, never a row without its file).
    assert len(media_files(media_root)) == 1


@pytest.mark.django_db(transaction=True)
def test_an_error_raised_after_the_commit_keeps_the_committed_file(media_root):
    # The failure of the issue: something raising in an on-commit callback, after COMMIT.
    program = F.make_program()
    sim = F.simulated_run(program=program)

    def broker_explodes():
        raise BrokerError("Connection refused")

    with pytest.raises(BrokerError), stored_files_guard() as created:
        run, _ = F.make_run(program=program, sim=sim)
        created.extend(r.file.name for r in run.raw_files.all())
        transaction.on_commit(broker_explodes)
    raw = RawFile.objects.get()
    # Truth: the committed row's SHA-256 matches the bytes still on disk.
    with raw.file.open("rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == raw.sha256
    assert BenchRun.objects.get().raw_files.get() == raw
