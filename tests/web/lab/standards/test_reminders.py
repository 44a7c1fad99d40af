"""Calibration reminders: the stage of each item from DYNERR_REMINDER_DAYS, one e-mail per
item, due date and stage to the QA leads (Django's mail outbox), recorded; nothing recorded
when the SMTP server refuses; the page of what is due."""

from __future__ import annotations

import datetime as dt
import socket

import pytest
from django.core.exceptions import ImproperlyConfigured
from django.urls import reverse
from django.utils import timezone

from dynerr_web.core import roles
from dynerr_web.lab.benches.services import bench_update
from dynerr_web.lab.standards import services
from dynerr_web.lab.standards.models import ReminderSent
from dynerr_web.lab.standards.reminders import due_items, reminders_send, stage_for
from dynerr_web.lab.standards.tasks import send_calibration_reminders
from dynerr_web.settings import _reminder_days
from tests.web import factories as F

pytestmark = pytest.mark.django_db

TODAY = timezone.localdate()


@pytest.fixture(autouse=True)
def _days(settings):
    settings.DYNERR_REMINDER_DAYS = (30, 7, 1)
    settings.SITE_URL = "https://lab.example"


@pytest.fixture
def leads(db):
    return [
        F.make_user(role=roles.QA_LEAD, email="lead1@lab.example"),
        F.make_user(role=roles.QA_LEAD, email="lead2@lab.example"),
        F.make_user(role=roles.QA_OPERATOR, email="op@lab.example"),
    ]


def _bench_due_in(days: int):
    bench = F.make_bench()
    return bench_update(bench=bench, calibration_due=TODAY + dt.timedelta(days=days))


@pytest.mark.parametrize(
    ("left", "stage"), [(31, None), (30, 30), (8, 30), (7, 7), (2, 7), (1, 1), (0, 1), (-5, 1)]
)
def test_the_stage_is_the_smallest_lead_day_not_below_the_days_left(left, stage):
    assert stage_for(left, (30, 7, 1)) == stage


def test_reminder_days_are_parsed_or_refused():
    assert _reminder_days("1, 30,7") == (30, 7, 1)
    with pytest.raises(ImproperlyConfigured):
        _reminder_days("30,a week")


def test_each_item_is_reminded_once_per_stage_to_the_leads(leads, mailoutbox):
    bench = _bench_due_in(7)
    far = _bench_due_in(100)
    lead = leads[0]
    standard = services.standard_create(code="enc-r", name="encoder", serial="E-5", user=lead)
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=340),
        due_on=TODAY + dt.timedelta(days=25),
    )
    sent = reminders_send(today=TODAY)
    # Truth: by construction, the bench is at the 7-day stage, the standard at the 30-day one.
    assert {(r.kind, r.object_pk, r.lead_days) for r in sent} == {
        ("bench", bench.pk, 7),
        ("standard", standard.pk, 30),
    }
    assert len(mailoutbox) == 2
    assert all(m.to == ["lead1@lab.example", "lead2@lab.example"] for m in mailoutbox)
    subjects = {m.subject for m in mailoutbox}
    assert any("in 7 days" in t and bench.code in t for t in subjects)
    assert any("in 25 days" in t and "enc-r" in t for t in subjects)
    assert "https://lab.example/standards/due/" in mailoutbox[0].body
    assert not ReminderSent.objects.filter(object_pk=far.pk, kind="bench").exists()

    assert reminders_send(today=TODAY) == [] and len(mailoutbox) == 2  # same day
    assert reminders_send(today=TODAY + dt.timedelta(days=1)) == []  # same stage
    later = reminders_send(today=TODAY + dt.timedelta(days=6))  # 1 day left
    assert [(r.object_pk, r.lead_days) for r in later] == [(bench.pk, 1)]
    assert len(mailoutbox) == 3 and ReminderSent.objects.count() == 3


def test_a_refused_smtp_connection_records_nothing(leads, settings):
    with socket.socket() as s:  # a free port on which nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    settings.EMAIL_BACKEND = "django.core.mail.backends.smtp.EmailBackend"
    settings.EMAIL_HOST, settings.EMAIL_PORT, settings.EMAIL_TIMEOUT = "127.0.0.1", port, 5
    _bench_due_in(1)
    with pytest.raises(OSError):
        reminders_send(today=TODAY)
    assert not ReminderSent.objects.exists()


def test_the_beat_task_sends_through_the_service(leads, mailoutbox):
    _bench_due_in(30)
    assert send_calibration_reminders.apply().get() == 1
    assert len(mailoutbox) == 1


def test_without_a_lead_address_nothing_is_sent_nor_recorded(mailoutbox):
    _bench_due_in(1)
    assert reminders_send(today=TODAY) == [] and not ReminderSent.objects.exists()


def test_the_due_page_lists_what_falls_due_with_the_last_reminder(client, leads, mailoutbox):
    soon = _bench_due_in(5)
    _bench_due_in(200)
    reminders_send(today=TODAY)
    client.force_login(F.make_user(role=roles.AUDITOR))
    html = client.get(reverse("standards:due")).content.decode()
    assert f'data-due="bench-{soon.pk}"' in html and "lead1@lab.example" in html
    assert "1 more item falls due later." in html
    items = due_items(today=TODAY)
    assert [i.days_left for i in items] == [5, 200]
