"""Job machinery shared by everything a worker analyses (bench runs, deterministic series, sea
trials): the job status and the stalled-state rule. Domain apps import from here; this module
imports no domain app."""

from __future__ import annotations

from django.conf import settings
from django.db import models
from django.utils import timezone
from django.utils.translation import gettext_lazy as _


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
