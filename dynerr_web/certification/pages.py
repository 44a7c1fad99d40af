"""What certification adds to lower contexts' pages (registered in ``CertificationConfig.ready``
through :mod:`dynerr_web.core.pages`): the device page's certificate list and the run page's
standing of σ against the device's tolerances."""

from __future__ import annotations

from django.urls import reverse
from django.utils.translation import gettext as _

from dynerr_web.core import pages
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.roles import has_role
from dynerr_web.testing.typetests.selectors import record_rows

from .models import TypeTestReport
from .selectors import certificates_of_device, certification_outlook
from .typetest_report import ISSUE_ROLES, report_content

__all__ = [
    "device_certificates_context",
    "register",
    "run_standing_context",
    "typetest_report_context",
]


def device_certificates_context(*, device) -> dict:
    """``device_certificates`` for templates/certificates/_device_certificates.html."""
    return {"device_certificates": certificates_of_device(device_id=device.pk)}


def run_standing_context(*, run, integrity_failures) -> dict:
    """How σ stands against the device's tolerance(s) and whether a certificate can pass:
    ``outlook`` (templates/certificates/_standing.html), ``can_certify`` and, when it cannot,
    ``certify_blocker`` (the first reason)."""
    outlook = certification_outlook(run=run, integrity_failures=integrity_failures)
    ctx: dict = {"outlook": outlook, "can_certify": any(o.can_pass for o in outlook)}
    blocked = [o for o in outlook if o.blocking]
    if not outlook:
        ctx["certify_blocker"] = _("no active tolerance exists for this device model and profile.")
    elif blocked and len(blocked) == len(outlook):
        ctx["certify_blocker"] = blocked[0].blocking[0].message
    elif not ctx["can_certify"]:
        ctx["certify_blocker"] = _("against every tolerance the verdict would be a fail.")
    return ctx


def typetest_report_context(*, record, user=None) -> dict:
    """What a device's type-test record page shows of its signed reports: ``typetest_reports``
    (issued, latest first), ``typetest_report_url`` (the latest's download, when there is
    one), ``typetest_report_stale`` (a result changed since), ``typetest_issue_url`` (the
    issue action, for QA leads)."""
    if record is None:
        return {}
    reports = list(TypeTestReport.objects.filter(record=record).order_by("-seq"))
    ctx: dict = {"typetest_reports": reports}
    if reports:
        ctx["typetest_report_url"] = reverse("certificates:typetest_report", args=[record.pk])
        ctx["typetest_report_stale"] = reports[0].content_sha256 != sha256_of(
            report_content(record_rows(record))
        )
    if user is not None and has_role(user, ISSUE_ROLES):
        ctx["typetest_issue_url"] = reverse("certificates:typetest_report_issue", args=[record.pk])
    return ctx


def register() -> None:
    pages.register_page_context("devices.device_detail", device_certificates_context)
    pages.register_page_context("benchruns.run_detail.result", run_standing_context)
    pages.register_page_context("typetests.record", typetest_report_context)
