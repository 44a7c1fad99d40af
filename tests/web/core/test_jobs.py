"""The job machinery of core.jobs: run_job's failure ladder and its log lines, idempotence,
the shared task options, the registry the stale-job sweep walks, and the one status view."""

from __future__ import annotations

import ast
import datetime as dt
import logging
import re
from pathlib import Path

import pytest
from django.db import OperationalError
from django.urls import resolve, reverse
from django.utils import timezone

from analysis.errors import AnalysisError, LogFormatError
from dynerr_web.core import jobs, roles
from dynerr_web.core.jobs import Status, run_job
from dynerr_web.core.views import job_status
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries
from dynerr_web.testing.seatrials.models import SeaTrialReference
from tests.web import factories as F

pytestmark = pytest.mark.django_db

CORE = Path(jobs.__file__).resolve().parent
DOMAIN_APPS = (
    "benches",
    "benchruns",
    "certificates",
    "devices",
    "home",
    "notifications",
    "rawfiles",
    "references",
    "seastates",
    "standards",
    "stats",
)


def _ago(seconds: float):
    return timezone.now() - dt.timedelta(seconds=seconds)


@pytest.fixture
def series():
    return DeterministicSeries.objects.create(
        device=F.make_device(),
        bench=F.make_bench(),
        operator=F.make_user(),
        tested_at=timezone.now(),
    )


@pytest.fixture
def trial():
    device = F.make_device()
    return SeaTrialReference.objects.create(
        name="trial",
        device=device,
        device_model=device.device_model,
        vessel="RV Test",
        axis="roll",
        reference_instrument="IMU",
        trial_date=timezone.localdate(),
    )


def _job_lines(caplog) -> list[str]:
    return [
        r.getMessage()
        for r in caplog.records
        if r.name == "dynerr.jobs" and r.getMessage().startswith("job ")
    ]


def _write_table(obj, value):
    obj.table = value
    return ["table"]


# ---- run_job ----------------------------------------------------------------------------------


def test_a_job_that_computes_is_done_with_one_line_per_transition(series, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")
    seen, done = [], []

    def compute(obj):
        # computed on the job as marked running, outside the write transaction
        seen.append((obj.status, obj.attempts))
        return {"cells": [1, 2]}

    out = run_job(
        DeterministicSeries, series.pk, compute=compute, write=_write_table, on_done=done.append
    )
    series.refresh_from_db()
    assert seen == [(Status.RUNNING, 1)]
    assert out.status == series.status == Status.DONE
    assert series.table == {"cells": [1, 2]} and series.error == "" and series.attempts == 1
    assert series.finished_at is not None and series.started_at <= series.finished_at
    assert [d.pk for d in done] == [series.pk]
    lines = _job_lines(caplog)
    assert lines[0] == f"job start model=DeterministicSeries pk={series.pk} attempt=1"
    assert re.fullmatch(
        rf"job done model=DeterministicSeries pk={series.pk} attempt=1 "
        r"duration_s=\d+\.\d{3}",
        lines[1],
    )
    assert len(lines) == 2


def test_an_analysis_error_fails_the_job_with_its_message_and_code(series, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")
    failed = []

    def compute(obj):
        raise LogFormatError("a.csv", 7, "no time column", code="no_time_column")

    def write(obj, value):
        raise AssertionError("write must not run after a failed compute")

    out = run_job(
        DeterministicSeries, series.pk, compute=compute, write=write, on_failed=failed.append
    )
    series.refresh_from_db()
    assert out.status == series.status == Status.FAILED
    assert series.error == str(LogFormatError("a.csv", 7, "no time column"))
    assert series.finished_at is not None and series.attempts == 1
    assert [f.pk for f in failed] == [series.pk]
    line = _job_lines(caplog)[-1]
    assert re.fullmatch(
        rf"job failed model=DeterministicSeries pk={series.pk} attempt=1 "
        r"code=no_time_column duration_s=\d+\.\d{3}",
        line,
    )


def test_an_analysis_error_without_a_code_is_logged_as_analysis_error(series, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")

    def compute(obj):
        raise AnalysisError("too short")

    run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert series.status == Status.FAILED and series.error == "too short"
    assert " code=analysis_error " in _job_lines(caplog)[-1]


def test_a_bug_fails_the_job_as_an_internal_error_and_never_leaves_it_running(series, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")

    def compute(obj):
        raise KeyError("band")

    run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert series.status == Status.FAILED
    assert series.error == "internal error: KeyError: 'band'"
    assert " code=internal_error " in _job_lines(caplog)[-1]
    # the traceback is logged too
    assert any(r.exc_info for r in caplog.records if r.levelno >= logging.ERROR)


def test_a_long_message_is_cut_to_the_stored_length(series):
    def compute(obj):
        raise AnalysisError("x" * 10_000)

    run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert len(series.error) == jobs.ERROR_MAX_CHARS


def test_the_database_away_propagates_so_the_task_retries(series, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")

    def compute(obj):
        raise OperationalError("server closed the connection")

    with pytest.raises(OperationalError):
        run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    # left running for the retry (which starts it again: attempts + 1) or for the sweep
    assert series.status == Status.RUNNING and series.attempts == 1
    assert re.fullmatch(
        rf"job retry model=DeterministicSeries pk={series.pk} attempt=1 "
        r"error=OperationalError duration_s=\d+\.\d{3}",
        _job_lines(caplog)[-1],
    )
    run_job(DeterministicSeries, series.pk, compute=lambda o: {"ok": 1}, write=_write_table)
    series.refresh_from_db()
    assert series.status == Status.DONE and series.attempts == 2


@pytest.mark.parametrize("status", [Status.DONE, Status.FAILED])
def test_a_finished_job_is_returned_unchanged(series, status, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")
    DeterministicSeries.objects.filter(pk=series.pk).update(status=status, attempts=1, error="kept")

    def compute(obj):
        raise AssertionError("a finished job is not computed again")

    out = run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert out.status == series.status == status
    assert series.attempts == 1 and series.error == "kept"
    assert _job_lines(caplog) == []  # no transition, no line


def test_a_job_finished_meanwhile_is_not_written_twice(series):
    def compute(obj):
        # another delivery of the same message finished it while this one computed
        DeterministicSeries.objects.filter(pk=series.pk).update(
            status=Status.DONE, table={"first": True}
        )
        return {"second": True}

    out = run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert out.status == Status.DONE and series.table == {"first": True}


def test_a_failure_never_overwrites_a_done_job(series):
    def compute(obj):
        DeterministicSeries.objects.filter(pk=series.pk).update(status=Status.DONE)
        raise AnalysisError("late")

    run_job(DeterministicSeries, series.pk, compute=compute, write=_write_table)
    series.refresh_from_db()
    assert series.status == Status.DONE and series.error == ""


def test_the_bench_run_analysis_logs_its_transitions(program_run, caplog):
    from dynerr_web.testing.benchruns import services

    caplog.set_level(logging.INFO, logger="dynerr.jobs")
    run = services.bench_run_analyse(run_id=program_run.pk)
    assert run.status == Status.DONE and run.result.sigma_deg == run.sigma_deg
    lines = _job_lines(caplog)
    assert lines[0] == f"job start model=BenchRun pk={run.pk} attempt=1"
    assert lines[1].startswith(f"job done model=BenchRun pk={run.pk} attempt=1 duration_s=")
    # a second delivery of the message is a no-op
    again = services.bench_run_analyse(run_id=run.pk)
    assert again.status == Status.DONE and again.attempts == 1
    assert len(_job_lines(caplog)) == 2


@pytest.fixture
def program_run():
    run, _ = F.make_run(program=F.make_program())
    return run


# ---- task options -----------------------------------------------------------------------------


def test_every_analysis_task_and_the_sweep_share_the_job_options():
    from dynerr_web.core import tasks as ctasks
    from dynerr_web.testing.benchruns import tasks as btasks
    from dynerr_web.testing.seatrials import tasks as rtasks

    for task in (
        btasks.analyse_run,
        btasks.analyse_series,
        rtasks.analyse_sea_trial,
        ctasks.requeue_stale_runs,
    ):
        for key, value in jobs.JOB_TASK_OPTIONS.items():
            assert getattr(task, key) == value, (task.name, key)


# ---- registry and sweep -----------------------------------------------------------------------


def test_each_app_registers_its_job_models_in_ready():
    registered = {(j.model, j.task, j.queued_field) for j in jobs.job_types()}
    assert registered >= {
        (BenchRun, "benchruns.analyse_run", "queued_at"),
        (DeterministicSeries, "benchruns.analyse_series", "created_at"),
        (SeaTrialReference, "references.analyse_sea_trial", "created_at"),
    }


def test_register_job_refuses_a_task_name_that_names_no_module():
    with pytest.raises(ValueError):
        jobs.register_job(SeaTrialReference, task="analyse_sea_trial")


def test_register_job_refuses_a_queue_field_the_model_does_not_wait_on():
    # the sweep and the model's `stalled` must read the same field
    with pytest.raises(ValueError, match="queued_at"):
        jobs.register_job(BenchRun, task="benchruns.analyse_run", queued_field="created_at")


@pytest.fixture
def only_registered(monkeypatch):
    """The registry holding only what the test registers."""
    monkeypatch.setattr(jobs, "_REGISTRY", {})
    sent = []
    monkeypatch.setattr(jobs, "send_task_on_commit", lambda *a: sent.append(a))
    return sent


def test_the_sweep_requeues_whatever_model_is_registered(only_registered, trial, series):
    sent = only_registered
    # A model core knows nothing about, under a task name of its own choosing.
    jobs.register_job(SeaTrialReference, task="fieldwork.analyse_trial")
    SeaTrialReference.objects.filter(pk=trial.pk).update(
        status=Status.RUNNING, attempts=1, started_at=_ago(600), heartbeat_at=_ago(300)
    )
    DeterministicSeries.objects.filter(pk=series.pk).update(
        status=Status.RUNNING, attempts=1, started_at=_ago(600), heartbeat_at=_ago(300)
    )
    assert jobs.requeue_stale_jobs() == 1
    assert sent == [("fieldwork.analyse_trial", trial.pk)]
    trial.refresh_from_db()
    series.refresh_from_db()
    assert trial.status == Status.QUEUED
    assert series.status == Status.RUNNING  # not registered: not swept


def test_the_sweep_resends_registered_work_left_queued(only_registered, trial):
    sent = only_registered
    jobs.register_job(SeaTrialReference, task="fieldwork.analyse_trial")
    assert jobs.requeue_stale_jobs() == 0  # just created: its message is on its way
    SeaTrialReference.objects.filter(pk=trial.pk).update(created_at=_ago(3600))
    assert jobs.requeue_stale_jobs() == 1
    assert sent == [("fieldwork.analyse_trial", trial.pk)]


def test_the_sweep_logs_each_job_it_sends_again(only_registered, trial, caplog):
    caplog.set_level(logging.INFO, logger="dynerr.jobs")
    jobs.register_job(SeaTrialReference, task="fieldwork.analyse_trial")
    SeaTrialReference.objects.filter(pk=trial.pk).update(
        status=Status.RUNNING, attempts=2, started_at=_ago(600), heartbeat_at=None
    )
    assert jobs.requeue_stale_jobs() == 1
    assert (
        f"job requeued model=SeaTrialReference pk={trial.pk} attempt=2 reason=worker_lost"
        in _job_lines(caplog)
    )


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize(
    "relpath",
    [
        "jobs.py",
        "tasks.py",
        "management/commands/requeue_stale_runs.py",
        "management/commands/runlocal.py",
    ],
)
def test_the_sweep_and_its_callers_in_core_import_no_domain_app(relpath):
    imported = _imported_modules(CORE / relpath)
    domain = {m for m in imported for app in DOMAIN_APPS if m.startswith(f"dynerr_web.{app}")}
    assert not domain, f"core/{relpath} imports {sorted(domain)}"


# ---- one status view --------------------------------------------------------------------------


def test_the_three_status_urls_are_one_view(series, trial, program_run):
    for name, pk in (
        ("benchruns:run_status", program_run.pk),
        ("benchruns:series_status", series.pk),
        ("references:trial_status", trial.pk),
    ):
        match = resolve(reverse(name, args=[pk]))
        assert match.func is job_status, name


def test_the_status_json_of_a_series_and_a_trial(client, series, trial):
    client.force_login(F.make_user(role=roles.MANAGER))
    for name, obj, detail in (
        ("benchruns:series_status", series, "benchruns:series_detail"),
        ("references:trial_status", trial, "references:trial_detail"),
    ):
        resp = client.get(reverse(name, args=[obj.pk]))
        assert resp["Cache-Control"] == "no-store"
        body = resp.json()
        assert body["id"] == obj.pk and body["status"] == "queued" and body["done"] is False
        assert body["url"] == reverse(detail, args=[obj.pk])
        assert body["stalled"] == "" and body["attempts"] == 0
    DeterministicSeries.objects.filter(pk=series.pk).update(created_at=_ago(3600))
    body = client.get(reverse("benchruns:series_status", args=[series.pk])).json()
    assert body["stalled"] == "not_picked_up"
    assert "sent again automatically" in body["message"]


def test_the_status_view_reads_only_the_job_fields(client, trial):
    client.force_login(F.make_user(role=roles.MANAGER))
    url = reverse("references:trial_status", args=[trial.pk])
    client.get(url)  # session, permissions warmed
    from django.db import connection
    from django.test.utils import CaptureQueriesContext

    with CaptureQueriesContext(connection) as ctx:
        body = client.get(url).json()
    job_queries = [
        q["sql"] for q in ctx.captured_queries if 'FROM "references_seatrialreference"' in q["sql"]
    ]
    assert len(job_queries) == 1  # no deferred field loaded afterwards
    assert '"summary"' not in job_queries[0] and '"curves"' not in job_queries[0]
    assert body["id"] == trial.pk
