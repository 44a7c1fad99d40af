"""Calibration reminders: what falls due (benches and reference standards) and the daily
e-mail to the QA leads ahead of each due date, each sending recorded once.

Stages are the lead days of ``settings.DYNERR_REMINDER_DAYS`` (e.g. 30, 7, 1). An item
``d`` days before its due date (negative: overdue) is at the smallest stage ``L ≥ d``; one
reminder is sent per item, due date and stage, so a beat that was down for a week sends the
current stage once instead of every missed one.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass

from django.conf import settings
from django.contrib.auth import get_user_model
from django.core.mail import send_mail
from django.db import IntegrityError, transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.lab.benches.models import Bench

from .models import ReferenceStandard, ReminderSent
from .selectors import current_calibrations

__all__ = ["DueItem", "due_items", "lead_recipients", "reminders_send", "stage_for"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DueItem:
    kind: str  # ReminderSent.Kind
    pk: int
    label: str
    due_on: dt.date
    days_left: int  # negative: overdue
    stage: int | None  # lead days the reminder is for; None: not yet within any
    last_sent: ReminderSent | None = None


def stage_for(days_left: int, lead_days) -> int | None:
    """The smallest lead day ``L`` with ``days_left ≤ L`` (overdue items: the smallest)."""
    within = [d for d in lead_days if days_left <= d]
    return min(within) if within else None


def due_items(*, today: dt.date | None = None, lead_days=None) -> list[DueItem]:
    """Benches and active reference standards by due date, soonest first, each with its stage
    and last reminder (queries do not grow with the number of items)."""
    today = today or timezone.localdate()
    lead_days = tuple(lead_days or settings.DYNERR_REMINDER_DAYS)
    rows = [
        (ReminderSent.Kind.BENCH, b.pk, f"{b.code} — {b.name}", b.calibration_due)
        for b in Bench.objects.order_by("code")
    ]
    standards = list(ReferenceStandard.objects.filter(active=True).order_by("code"))
    by_pk = {s.pk: s for s in standards}
    for cal in current_calibrations(standards, today):
        s = by_pk[cal.standard_id]
        rows.append(
            (
                ReminderSent.Kind.STANDARD,
                s.pk,
                f"{s.code} — {s.name}" + (f" ({s.serial})" if s.serial else ""),
                cal.due_on,
            )
        )
    last: dict[tuple[str, int], ReminderSent] = {}
    for r in ReminderSent.objects.order_by("sent_at"):
        last[(r.kind, r.object_pk)] = r
    items = []
    for kind, pk, label, due in rows:
        left = (due - today).days
        items.append(
            DueItem(
                kind=kind,
                pk=pk,
                label=label,
                due_on=due,
                days_left=left,
                stage=stage_for(left, lead_days),
                last_sent=last.get((kind, pk)),
            )
        )
    return sorted(items, key=lambda i: (i.due_on, i.kind, i.label))


def lead_recipients() -> list[str]:
    """E-mail addresses of the active QA leads."""
    users = (
        get_user_model()
        .objects.filter(is_active=True, groups__name=roles.QA_LEAD)
        .exclude(email="")
        .order_by("email")
    )
    return sorted({u.email for u in users})


def _message(item: DueItem) -> tuple[str, str]:
    if item.days_left < 0:
        subject = _("Calibration overdue: %(item)s (due %(due)s)")
    else:
        subject = _("Calibration due in %(n)s days: %(item)s (due %(due)s)")
    subject = subject % {"item": item.label, "due": item.due_on.isoformat(), "n": item.days_left}
    body = _(
        "%(item)s falls due for calibration on %(due)s (%(n)s days from today). Runs "
        "made after that day are flagged and cannot be certified. What is due: "
        "%(url)s"
    ) % {
        "item": item.label,
        "due": item.due_on.isoformat(),
        "n": item.days_left,
        "url": settings.SITE_URL.rstrip("/") + "/standards/due/",
    }
    return subject, body


def reminders_send(*, today: dt.date | None = None) -> list[ReminderSent]:
    """Send the reminders due today (the daily beat task's service). Idempotent: a reminder
    already recorded for an item's due date and stage, or for the item today, is not sent
    again. Each e-mail and its record are one transaction: a mail server that refuses leaves
    no record, so the next run tries again."""
    today = today or timezone.localdate()
    to = lead_recipients()
    if not to:
        log.warning("calibration reminders: no active QA lead has an e-mail address")
        return []
    sent = []
    for item in due_items(today=today):
        if item.stage is None:
            continue
        if ReminderSent.objects.filter(
            kind=item.kind, object_pk=item.pk, due_on=item.due_on, lead_days=item.stage
        ).exists():
            continue
        subject, body = _message(item)
        rec = ReminderSent(
            kind=item.kind,
            object_pk=item.pk,
            label=item.label[:200],
            due_on=item.due_on,
            lead_days=item.stage,
            sent_on=today,
            recipients=", ".join(to),
        )
        try:
            with transaction.atomic(), audit_context(reason="calibration reminder"):
                rec.save()
                send_mail(subject, body, settings.DEFAULT_FROM_EMAIL, to)
        except IntegrityError:  # another worker sent it (or this item was reminded today)
            continue
        sent.append(rec)
    return sent
