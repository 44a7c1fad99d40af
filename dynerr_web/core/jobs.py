"""Job machinery shared by everything a worker analyses (bench runs, deterministic series, sea
trials): the job status and fields (:class:`AnalysisJob`), the stalled-state rule, the failure
ladder with one log line per transition (:func:`run_job`), the worker's heartbeat, the Celery
task options (:func:`job_task`), sending a task after the commit, and the registry of job
models that the stale-job sweep (:func:`requeue_stale_jobs`) walks.

Domain apps import from here and fill the registry in their ``AppConfig.ready()``
(:func:`register_job`); this module imports no domain app.
"""

from __future__ import annotations

import datetime as dt
import logging
import threading
import time
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, ClassVar, Self

from celery import current_app, shared_task
from django.conf import settings
from django.db import OperationalError, connection, models, transaction
from django.db.models import Q
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from analysis.errors import AnalysisError

from .audit import audit_context

__all__ = [
    "JOB_TASK_OPTIONS",
    "AnalysisJob",
    "JobType",
    "Status",
    "heartbeat",
    "job_task",
    "job_types",
    "register_job",
    "requeue_stale_jobs",
    "run_job",
    "send_task_now",
    "send_task_on_commit",
    "stalled_state",
]

log = logging.getLogger("dynerr.jobs")

#: Longest error message kept on a failed job.
ERROR_MAX_CHARS = 4000


class Status(models.TextChoices):
    QUEUED = "queued", _("queued")
    RUNNING = "running", _("running")
    DONE = "done", _("done")
    FAILED = "failed", _("failed")


def stalled_state(obj, *, queued_field: str) -> str:
    """``""``, or why a job is stuck: ``"worker_lost"`` (running, no heartbeat for
    ``DYNERR_STALE_RUN_SECONDS``) or ``"not_picked_up"`` (queued for longer than
    ``DYNERR_QUEUED_RESEND_SECONDS``). The sweep re-queues / re-sends such work."""
    now = timezone.now()
    if obj.status == Status.RUNNING:
        beat = obj.heartbeat_at or obj.started_at
        if beat is not None and (now - beat).total_seconds() > settings.DYNERR_STALE_RUN_SECONDS:
            return "worker_lost"
    elif obj.status == Status.QUEUED:
        since = getattr(obj, queued_field, None)
        if since is not None and (
            (now - since).total_seconds() > settings.DYNERR_QUEUED_RESEND_SECONDS
        ):
            return "not_picked_up"
    return ""


class AnalysisJob(models.Model):
    """The fields of anything a worker analyses: ``queued`` → ``running`` → ``done`` |
    ``failed``, the error of a failed one, how many times a worker started it, and when it
    started, last wrote a heartbeat and finished. Written by :func:`run_job` and the sweep.

    ``queued_field`` names the timestamp the job waits in the queue since (reset by the sweep
    when it re-sends a job with a ``queued_at`` field).
    """

    queued_field: ClassVar[str] = "created_at"
    # Django gives each concrete job model its default manager; declared (annotation only,
    # nothing at run time) so the registry's `type[AnalysisJob]` can reach it.
    objects: ClassVar[models.Manager[Self]]

    status = models.CharField(
        _("status"), max_length=10, choices=Status.choices, default=Status.QUEUED
    )
    error = models.TextField(_("error"), blank=True)
    attempts = models.PositiveIntegerField(default=0)
    started_at = models.DateTimeField(null=True, blank=True)
    # Written by the worker every DYNERR_HEARTBEAT_SECONDS while it analyses the job; a
    # "running" job whose heartbeat is older than DYNERR_STALE_RUN_SECONDS has lost its worker.
    heartbeat_at = models.DateTimeField(null=True, blank=True)
    finished_at = models.DateTimeField(null=True, blank=True)

    class Meta:
        abstract = True

    @property
    def stalled(self) -> str:
        """``""``, or why the job is stuck: ``"worker_lost"`` (running, no heartbeat for
        ``DYNERR_STALE_RUN_SECONDS``) or ``"not_picked_up"`` (queued for longer than
        ``DYNERR_QUEUED_RESEND_SECONDS``). The sweep re-queues / re-sends such work."""
        return stalled_state(self, queued_field=self.queued_field)


#: The fields the job status JSON reads (plus the model's ``queued_field``).
JOB_STATUS_FIELDS = (
    "pk",
    "status",
    "error",
    "attempts",
    "started_at",
    "heartbeat_at",
    "finished_at",
)


# ---- the registry ---------------------------------------------------------------------------


@dataclass(frozen=True)
class JobType:
    """A registered job model: the Celery task (``"<area>.<function>"``) that analyses one by
    id, and the field it waits in the queue since."""

    model: type[AnalysisJob]
    task: str
    queued_field: str


_REGISTRY: dict[str, JobType] = {}


def register_job(
    model: type[AnalysisJob], *, task: str, queued_field: str | None = None
) -> JobType:
    """Register `model` as a job the sweep watches; called from the app's ``AppConfig.ready()``.

    `task` is the Celery task name ``"<area>.<function>"`` (``@job_task(name)`` in the area's
    ``tasks`` module; it takes the job's id); `queued_field` defaults to the model's
    ``queued_field`` and must agree with it (the sweep and ``stalled`` read the same field).
    Registering the same model again replaces its entry.
    """
    if task.count(".") != 1:
        raise ValueError(f"task {task!r} is not '<app>.<function>'")
    own = getattr(model, "queued_field", None)
    if queued_field and own and queued_field != own:
        raise ValueError(f"{model.__name__} waits in the queue since {own!r}, not {queued_field!r}")
    field = queued_field or own or "created_at"
    entry = JobType(model=model, task=task, queued_field=field)
    _REGISTRY[model._meta.label_lower] = entry
    return entry


def job_types() -> tuple[JobType, ...]:
    """The registered job models, in registration order."""
    return tuple(_REGISTRY.values())


# ---- sending tasks ----------------------------------------------------------------------------


def send_task_on_commit(task: str, obj_id: int) -> None:
    """Send the Celery task named ``task`` (``"benchruns.analyse_run"``) with ``obj_id`` to a
    worker once the transaction commits.

    Best effort: the rows are committed by then, so a broker that cannot take the message
    (down, restarting, full) is logged and the object stays ``queued``; the sweep
    (:func:`requeue_stale_jobs`) sends it again. The caller's request still succeeds.
    """
    transaction.on_commit(lambda: send_task_now(task, obj_id))


def _task(name: str):
    """The registered Celery task ``name`` (the task modules imported first if need be: a web
    process imports them only when it sends one). ``current_app`` is ``dynerr_web.celery``'s,
    made when the project package is imported."""
    if name not in current_app.tasks:
        current_app.loader.import_default_modules()
    return current_app.tasks[name]


def send_task_now(task: str, obj_id: int) -> bool:
    """Publish the task now; False (logged, never raised) when the broker refuses it."""
    fn = _task(task)
    try:
        fn.delay(obj_id)
    except Exception as exc:
        if fn.app.conf.task_always_eager:  # no broker involved: the task itself raised
            raise
        log.warning(
            "could not send %s(%s) to the broker (%s: %s); it stays queued and the "
            "stale-work sweep sends it again",
            task,
            obj_id,
            type(exc).__name__,
            exc,
        )
        return False
    return True


# ---- Celery task options ----------------------------------------------------------------------

#: Options of every analysis task. ``acks_late`` and ``reject_on_worker_lost`` put a task back
#: on the queue when the pool process dies mid-analysis; a database that is briefly
#: unavailable (``OperationalError``, which :func:`run_job` lets through) retries with back-off.
JOB_TASK_OPTIONS: dict[str, Any] = {
    "acks_late": True,
    "reject_on_worker_lost": True,
    "autoretry_for": (OperationalError,),
    "retry_backoff": 5,
    "retry_backoff_max": 300,
    "retry_jitter": True,
    "max_retries": 8,
}


def job_task(name: str, **options):
    """``@shared_task(name=name, **JOB_TASK_OPTIONS)``: the decorator of every analysis task
    (and of the sweep). `options` override single options."""
    return shared_task(name=name, **{**JOB_TASK_OPTIONS, **options})


# ---- the worker side ------------------------------------------------------------------------


@contextmanager
def heartbeat(model, obj_id: int, *, interval_s: float | None = None):
    """Write ``heartbeat_at = now`` on a running object every `interval_s` seconds meanwhile.

    A daemon thread of the worker process (its own database connection, closed at the end)
    does it, so it stops with the process: a worker SIGKILLed mid-analysis leaves a heartbeat
    that ages, and :func:`requeue_stale_jobs` re-queues the work after
    ``DYNERR_STALE_RUN_SECONDS``. Off for eager tasks (tests) and `interval_s` ≤ 0. The
    heartbeat is a queryset ``UPDATE`` of one technical column, on purpose not an audited
    change.
    """
    interval = settings.DYNERR_HEARTBEAT_SECONDS if interval_s is None else interval_s
    if interval <= 0 or settings.CELERY_TASK_ALWAYS_EAGER:
        yield
        return
    stop = threading.Event()

    def _beat() -> None:
        try:
            while not stop.wait(interval):
                try:
                    model.objects.filter(pk=obj_id, status=Status.RUNNING).update(
                        heartbeat_at=timezone.now()
                    )
                except Exception:  # a missed beat is not fatal; the next one may pass
                    log.warning("heartbeat of %s %s failed", model.__name__, obj_id, exc_info=True)
        finally:
            connection.close()

    thread = threading.Thread(
        target=_beat, name=f"heartbeat-{model.__name__}-{obj_id}", daemon=True
    )
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5)


def _job_start(model, pk: int):
    """Lock, skip a finished job, else mark it running. Returns (obj, started).

    The start is the first heartbeat (see :func:`heartbeat`).
    """
    with transaction.atomic():
        obj = model.objects.select_for_update().get(pk=pk)
        if obj.status in (Status.DONE, Status.FAILED):
            return obj, False
        obj.status = Status.RUNNING
        obj.attempts += 1
        obj.started_at = obj.heartbeat_at = timezone.now()
        obj.error = ""
        obj.save(update_fields=["status", "attempts", "started_at", "heartbeat_at", "error"])
    return obj, True


def _job_fail(model, pk: int, message: str, on_failed):
    """Mark the job failed with `message` (a done job stays done); `on_failed(obj)` runs in the
    same transaction when the job is failed."""
    with transaction.atomic():
        obj = model.objects.select_for_update().get(pk=pk)
        if obj.status == Status.DONE:
            return obj
        obj.status = Status.FAILED
        obj.error = message[:ERROR_MAX_CHARS]
        obj.finished_at = timezone.now()
        obj.save(update_fields=["status", "error", "finished_at"])
        if on_failed is not None:
            on_failed(obj)
    return obj


def _fields(model, pk: int, attempt: int) -> str:
    return f"model={model.__name__} pk={pk} attempt={attempt}"


def run_job(
    model,
    pk: int,
    *,
    compute: Callable[[Any], Any],
    write: Callable[[Any, Any], Iterable[str] | None],
    queryset=None,
    on_done: Callable[[Any], None] | None = None,
    on_failed: Callable[[Any], None] | None = None,
):
    """Analyse job `pk` of `model` (an :class:`AnalysisJob`) once; the worker's service.

    Idempotent: a job that is ``done`` or ``failed`` is returned unchanged. Otherwise it is
    marked ``running`` (attempts + 1, the start is its first heartbeat) and, while a heartbeat
    thread keeps it alive, ``compute(obj)`` runs outside any transaction on the job read again
    (from `queryset` when given, for its related rows). Its value goes to ``write(locked_obj,
    value)`` in one transaction with the job locked: `write` sets the result fields and
    returns their names (saved with ``status=done``, ``finished_at`` and an empty error), or
    None when the result is already there (the job is returned as it is). ``on_done(obj)``
    then runs in the same transaction.

    The failure ladder: an :class:`~analysis.errors.AnalysisError` from `compute` marks the job
    ``failed`` with its message; any other exception too, as ``internal error: <type>: <msg>``
    (logged with its traceback), so a bug never leaves a job ``running``; an
    ``OperationalError`` (the database away) propagates so the Celery task retries.
    ``on_failed(obj)`` runs in the transaction that fails the job.

    Each transition logs one line on ``dynerr.jobs``: ``job start model=… pk=… attempt=…``,
    ``job done … duration_s=…``, ``job failed … code=… duration_s=…``, ``job retry … error=…``.
    """
    obj, started = _job_start(model, pk)
    if not started:
        log.debug("job skipped model=%s pk=%s status=%s", model.__name__, pk, obj.status)
        return obj
    who = _fields(model, pk, obj.attempts)
    log.info("job start %s", who)
    t0 = time.monotonic()
    with heartbeat(model, pk):
        if settings.DYNERR_TEST_ANALYSIS_DELAY_S:  # fault-injection tests only (settings.py)
            time.sleep(settings.DYNERR_TEST_ANALYSIS_DELAY_S)
        obj = (queryset if queryset is not None else model.objects).get(pk=pk)
        try:
            value = compute(obj)
        except OperationalError as err:
            log.warning(
                "job retry %s error=%s duration_s=%.3f",
                who,
                type(err).__name__,
                time.monotonic() - t0,
            )
            raise
        except AnalysisError as err:
            code = err.code or "analysis_error"
            obj = _job_fail(model, pk, str(err), on_failed)
            log.warning("job failed %s code=%s duration_s=%.3f", who, code, time.monotonic() - t0)
            return obj
        except Exception as err:  # a bug must not leave the job "running" for ever
            log.exception("analysis of %s %s failed", model._meta.verbose_name, pk)
            obj = _job_fail(model, pk, f"internal error: {type(err).__name__}: {err}", on_failed)
            log.error(
                "job failed %s code=internal_error duration_s=%.3f", who, time.monotonic() - t0
            )
            return obj
    with transaction.atomic():
        obj = model.objects.select_for_update().get(pk=pk)
        if obj.status == Status.DONE:
            return obj
        fields = write(obj, value)
        if fields is None:
            return obj
        obj.status = Status.DONE
        obj.finished_at = timezone.now()
        obj.error = ""
        obj.save(update_fields=[*fields, "status", "finished_at", "error"])
        if on_done is not None:
            on_done(obj)
    log.info("job done %s duration_s=%.3f", who, time.monotonic() - t0)
    return obj


# ---- the stale-job sweep ----------------------------------------------------------------------


def requeue_stale_jobs(
    *, older_than_s: float | None = None, queued_older_than_s: float | None = None
) -> int:
    """Send back to the queue the work a dead worker (or a lost message) left behind.

    For every registered job model (:func:`register_job`): jobs ``running`` whose worker has
    not written a heartbeat (:func:`heartbeat`, or the start when there is none) for
    `older_than_s` seconds (default ``settings.DYNERR_STALE_RUN_SECONDS``, a minute) go back to
    ``queued`` and are sent again when the transaction commits; ones still ``queued`` for
    `queued_older_than_s` seconds (default `older_than_s` when that is given, else
    ``settings.DYNERR_QUEUED_RESEND_SECONDS``) are sent again, and their queue time is reset
    (when it is a ``queued_at`` field) so each is re-sent at most once per period. The analysis
    is idempotent (a re-delivered message of finished work is a no-op; a result is written
    once, under ``SELECT … FOR UPDATE``), so a duplicate message is harmless. Rows another
    sweep holds are skipped (``skip_locked``). Returns how many were sent.
    """
    limit = settings.DYNERR_STALE_RUN_SECONDS if older_than_s is None else older_than_s
    if queued_older_than_s is None:
        queued_older_than_s = (
            settings.DYNERR_QUEUED_RESEND_SECONDS if older_than_s is None else older_than_s
        )
    now = timezone.now()
    cutoff = now - dt.timedelta(seconds=float(limit))
    queued_cutoff = now - dt.timedelta(seconds=float(queued_older_than_s))
    count = 0
    lost = Q(heartbeat_at__lt=cutoff) | Q(heartbeat_at__isnull=True, started_at__lt=cutoff)
    with transaction.atomic(), audit_context(reason="stale analysis re-queued"):
        for job in job_types():
            model, queued_field = job.model, job.queued_field
            resets_queue_time = queued_field == "queued_at"
            running = model.objects.select_for_update(skip_locked=True).filter(
                lost, status=Status.RUNNING
            )
            for obj in running:
                obj.status = Status.QUEUED
                update = ["status"]
                if resets_queue_time:
                    setattr(obj, queued_field, now)
                    update.append(queued_field)
                obj.save(update_fields=update)
                send_task_on_commit(job.task, obj.pk)
                log.info(
                    "job requeued model=%s pk=%s attempt=%s reason=worker_lost",
                    model.__name__,
                    obj.pk,
                    obj.attempts,
                )
                count += 1
            waiting = model.objects.select_for_update(skip_locked=True).filter(
                status=Status.QUEUED, **{f"{queued_field}__lt": queued_cutoff}
            )
            for obj in waiting:
                if resets_queue_time:
                    setattr(obj, queued_field, now)
                    obj.save(update_fields=[queued_field])
                send_task_on_commit(job.task, obj.pk)
                log.info(
                    "job resent model=%s pk=%s attempt=%s reason=not_picked_up",
                    model.__name__,
                    obj.pk,
                    obj.attempts,
                )
                count += 1
    if count:
        log.warning(
            "re-sent %d stale analyses (no heartbeat for %s s, or queued for %s s)",
            count,
            limit,
            queued_older_than_s,
        )
    return count
