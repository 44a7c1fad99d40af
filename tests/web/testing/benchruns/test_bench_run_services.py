"""Bench runs through the services: upload checks, storage, analysis, idempotence, re-queue."""

from __future__ import annotations

import datetime as dt
import hashlib
import math

import pytest
from django.core.exceptions import ValidationError
from django.utils import timezone

from analysis.errors import AnalysisError, LogFormatError
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import raw_file_store
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun, Status
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db


@pytest.fixture
def program():
    return F.make_program()


@pytest.fixture
def sim(program):
    return F.simulated_run(program=program)


def test_it_stores_the_log_with_the_sha256_of_its_bytes(program, sim, media_root):
    upload = F.simulated_csv(sim)
    content = upload.read()
    run, _ = F.make_run(program=program, sim=sim)
    raw = run.raw_files.get()
    # Reference: hashlib over the uploaded bytes, independent of the streamed digest.
    assert raw.sha256 == hashlib.sha256(content).hexdigest()
    assert raw.size == len(content)
    with raw.file.open("rb") as fh:
        assert fh.read() == content
    assert f"raw/{raw.sha256[:2]}/{raw.sha256}/" in raw.file.name
    assert raw.summary["format"] == "csv"


def test_identical_content_is_stored_once(program, sim, media_root):
    device = F.make_device()
    first, _ = F.make_run(program=program, sim=sim, device=device)
    second, _ = F.make_run(program=program, sim=sim, device=device)
    assert first.pk != second.pk
    assert first.raw_files.get().pk == second.raw_files.get().pk
    assert RawFile.objects.count() == 1
    assert len(media_files(media_root)) == 1


def test_a_bad_log_leaves_no_row_and_no_file(program, media_root):
    device = F.make_device()
    operator = F.make_user()
    bad = F.csv_bytes([[0.0, 1.0, 1.1], [0.05, 1.2, 1.3]]) + b"0.10,abc,1.4\n"
    audit_before = AuditEntry.objects.count()
    with pytest.raises(ValidationError) as exc:
        services.bench_run_create(
            device=device,
            bench=program.bench,
            operator=operator,
            log=F.uploaded("broken.csv", bad),
            program=program,
        )
    message = str(exc.value)
    # The reader names the file and the line (header is line 1, the bad row is line 4).
    assert "broken.csv" in message and "line 4" in message
    assert BenchRun.objects.count() == 0
    assert RawFile.objects.count() == 0
    assert media_files(media_root) == []
    assert AuditEntry.objects.count() == audit_before


def test_a_file_above_the_upload_limit_is_refused_before_reading(program, settings, media_root):
    settings.DYNERR_MAX_UPLOAD_MB = 1
    big = F.uploaded("big.csv", b"time_s,reference_deg,device_deg\n" + b"0,0,0\n" * 200_000)
    with pytest.raises(ValidationError, match="1 MB upload limit"):
        services.bench_run_create(
            device=F.make_device(),
            bench=program.bench,
            operator=F.make_user(),
            log=big,
            program=program,
        )
    assert RawFile.objects.count() == 0 and media_files(media_root) == []


def test_raw_file_store_keeps_a_file_once_and_refuses_an_empty_one(media_root):
    user = F.make_user()
    a = raw_file_store(uploaded=F.uploaded("a.csv", "t,x\n1,2\n"), role="log", user=user)
    b = raw_file_store(uploaded=F.uploaded("b.csv", "t,x\n1,2\n"), role="log", user=user)
    assert a.pk == b.pk and a.sha256 == hashlib.sha256(b"t,x\n1,2\n").hexdigest()
    with pytest.raises(ValidationError, match="empty"):
        raw_file_store(uploaded=F.uploaded("e.csv", b""), role="log", user=user)


def test_a_run_is_analysed_to_the_simulators_analytic_sigma(
    program, sim, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    run.refresh_from_db()
    assert run.status == Status.DONE, run.error
    result = run.result
    # Reference: the simulator's analytic σ (Σ A_i²/2·|H(f_i)−1|² + nonlinear + noise); the
    # estimate's own 95 % interval must contain it, and the point estimate lie within 5 %.
    assert result.sigma_ci_low_deg <= sim.sigma_analytic <= result.sigma_ci_high_deg
    assert result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)
    assert result.mean_deg == pytest.approx(sim.mean_analytic, abs=0.01)
    # Point 1 of METHOD.md: spectral σ and time-domain σ agree.
    assert result.sigma_time_deg == pytest.approx(result.sigma_deg, rel=0.02)
    assert run.sigma_deg == result.sigma_deg and run.motion_valid is True
    assert result.analysis_version
    assert run.attempts == 1 and run.finished_at >= run.started_at


def test_the_content_hash_covers_what_was_stored(program, sim, django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    r = AnalysisResult.objects.get(run=run)
    expected = services.canonical_sha256(
        {
            "analysis_version": r.analysis_version,
            "params": r.params,
            "summary": r.summary,
            "curves": r.curves,
            "motion_check": r.motion_check,
        }
    )
    assert r.content_sha256 == expected


def test_the_result_is_immutable(program, sim, django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    result = AnalysisResult.objects.get(run=run)
    result.sigma_deg = 0.0
    with pytest.raises(ValidationError):
        result.save()
    with pytest.raises(ValidationError):
        result.delete()
    raw = run.raw_files.get()
    with pytest.raises(ValidationError):
        raw.delete()


def test_analysing_twice_leaves_the_first_result(program, sim, django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, sim=sim)
    first = AnalysisResult.objects.get(run=run)
    again = services.bench_run_analyse(run_id=run.pk)
    assert again.status == Status.DONE and again.attempts == 1
    assert AnalysisResult.objects.get(run=run).pk == first.pk
    assert AnalysisResult.objects.count() == 1


def test_an_analysis_error_marks_the_run_failed_with_its_message(program, sim, monkeypatch):
    run, _ = F.make_run(program=program, sim=sim)

    def refuse(*args, **kwargs):
        raise AnalysisError("record of 3 s is shorter than the 20 s the resolution needs")

    monkeypatch.setattr(services.analyse, "evaluate_pair", refuse)
    run = services.bench_run_analyse(run_id=run.pk)
    assert run.status == Status.FAILED
    assert "shorter than the 20 s" in run.error
    assert not AnalysisResult.objects.filter(run=run).exists()


def test_a_run_on_a_bench_out_of_calibration_is_flagged(media_root):
    bench = F.make_bench(in_calibration=False)
    program = F.make_program(bench=bench)
    run, _ = F.make_run(program=program)
    assert run.bench_in_calibration is False
    ok, _ = F.make_run(program=F.make_program())
    assert ok.bench_in_calibration is True


def test_a_program_made_for_another_bench_is_refused(program, sim):
    other = F.make_bench()
    with pytest.raises(ValidationError, match="made for bench"):
        services.bench_run_create(
            device=F.make_device(),
            bench=other,
            operator=F.make_user(),
            log=F.simulated_csv(sim),
            program=program,
        )


def test_a_log_too_slow_for_the_motion_band_is_refused(program):
    # 1 Hz cannot show the paper vessel's band up to 0.6 Hz (Nyquist 0.5 Hz).
    slow = F.simulated_run(program=program, fs=1.0)
    with pytest.raises(ValidationError, match="cannot show the motion band"):
        services.bench_run_create(
            device=F.make_device(),
            bench=program.bench,
            operator=F.make_user(),
            log=F.simulated_csv(slow),
            program=program,
        )
    assert BenchRun.objects.count() == 0


def test_a_stale_running_run_is_requeued_and_finished(
    program, sim, django_capture_on_commit_callbacks
):
    run, _ = F.make_run(program=program, sim=sim)
    # A worker took the run and died: it stays "running" with an old start time.
    BenchRun.objects.filter(pk=run.pk).update(
        status=Status.RUNNING, attempts=1, started_at=timezone.now() - dt.timedelta(hours=2)
    )
    fresh, _ = F.make_run(program=program, sim=F.simulated_run(program=program, seed=3))
    BenchRun.objects.filter(pk=fresh.pk).update(status=Status.RUNNING, started_at=timezone.now())
    with django_capture_on_commit_callbacks(execute=True):
        n = services.bench_run_requeue_stale(older_than_s=3600)
    assert n == 1
    run.refresh_from_db()
    fresh.refresh_from_db()
    assert run.status == Status.DONE and run.attempts == 2
    assert fresh.status == Status.RUNNING


def test_a_run_whose_message_was_lost_is_sent_again(
    program, sim, django_capture_on_commit_callbacks
):
    run, _ = F.make_run(program=program, sim=sim)  # queued; its on_commit never ran here
    BenchRun.objects.filter(pk=run.pk).update(queued_at=timezone.now() - dt.timedelta(hours=1))
    with django_capture_on_commit_callbacks(execute=True):
        assert services.bench_run_requeue_stale(older_than_s=600) == 1
    run.refresh_from_db()
    assert run.status == Status.DONE and run.attempts == 1


def test_log_preview_shows_columns_and_raises_the_readers_message(program, sim):
    preview = services.log_preview(uploaded=F.simulated_csv(sim, "p.csv"), role="log")
    assert preview["format"] == "csv"
    assert [c["role"] for c in preview["columns"]] == ["time", "reference", "device"]
    assert preview["fs_hz"] == pytest.approx(20.0)
    assert preview["sha256"] and preview["name"] == "p.csv"
    bad = F.csv_bytes([[0, 1, 1]]) + b"0.1,1,\xff\n0.05,1,1\n"
    with pytest.raises(LogFormatError) as exc:
        services.log_preview(uploaded=F.uploaded("bad.csv", bad), role="log")
    assert exc.value.line is not None and "bad.csv" in str(exc.value)


def test_a_too_slow_bench_log_is_named_as_the_clock_that_cannot_show_the_band(program, media_root):
    # The pair is put on the bench log's clock, so its rate (1 Hz here, below the 2 × 0.6 Hz
    # the paper vessel's motion band needs) is the bench log's; the 20 Hz device log is fine.
    t_dev = [i / 20.0 for i in range(20 * 120)]
    t_bench = [float(i) for i in range(120)]
    # both move (a constant record is refused first, for its own reason)
    roll = [[t, 3.0 * math.sin(2 * math.pi * 0.05 * t)] for t in t_dev]
    device_log = F.csv_bytes(roll, header="time_s,device_deg")
    bench = [[t, 3.0 * math.sin(2 * math.pi * 0.05 * t)] for t in t_bench]
    bench_log = F.csv_bytes(bench, header="time_s,reference_deg")
    with pytest.raises(ValidationError) as exc:
        services.bench_run_create(
            device=F.make_device(),
            bench=program.bench,
            operator=F.make_user(),
            program=program,
            log=F.uploaded("device.csv", device_log),
            bench_log=F.uploaded("bench-1hz.csv", bench_log),
        )
    errors = exc.value.message_dict
    assert list(errors) == ["bench_log"]
    assert errors["bench_log"][0].startswith("bench-1hz.csv: sampled at 1 Hz")
    assert BenchRun.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []
