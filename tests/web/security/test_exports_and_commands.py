"""Text typed into the system (a serial, a name) cannot run as a formula in a manager's
spreadsheet export, and the demo data command cannot plant known passwords in production."""

from __future__ import annotations

import csv
import io

import pytest
from django.contrib.auth.models import User
from django.core.management import CommandError, call_command
from django.urls import reverse
from openpyxl import load_workbook

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db

FORMULA = '=HYPERLINK("http://evil.example/?"&A1,"click")'


@pytest.fixture
def device():
    return F.make_device(serial=FORMULA, batch=F.make_batch())


def test_an_xlsx_export_keeps_a_serial_that_looks_like_a_formula_as_text(client, device):
    client.force_login(F.make_user(role=roles.MANAGER))
    resp = client.get(reverse("stats:device_export", args=[device.pk, "xlsx"]))
    assert resp.status_code == 200
    ws = load_workbook(io.BytesIO(resp.content))["device"]
    cells = [c for row in ws.iter_rows() for c in row if c.value == FORMULA]
    assert cells, "the serial is in the sheet"
    assert all(c.data_type == "s" for c in cells)  # "f" would be a live formula


def test_a_csv_export_defuses_a_serial_that_looks_like_a_formula(client, device):
    client.force_login(F.make_user(role=roles.MANAGER))
    resp = client.get(reverse("stats:device_export", args=[device.pk, "csv"]))
    cells = [c for row in csv.reader(io.StringIO(resp.content.decode("utf-8-sig"))) for c in row]
    assert "'" + FORMULA in cells and FORMULA not in cells


def test_demo_data_refuses_to_run_in_production(settings):
    settings.DYNERR_ENV = "prod"
    admin = F.make_user(role=roles.ADMIN, username="admin")
    with pytest.raises(CommandError, match="DYNERR_ENV=prod"):
        call_command("demo_data", "--quiet-users", stdout=io.StringIO())
    admin.refresh_from_db()
    assert admin.check_password(F.PASSWORD)  # not reset to the demo password
    assert not User.objects.filter(username__in=["operator", "lead", "manager"]).exists()


@pytest.fixture
def formula_reason(device):
    """An audited event whose user-typed reason is a formula (it starts its CSV cell)."""
    from dynerr_web.core.audit import audit_event

    audit_event(device, "note", reason=FORMULA)
    return device


def test_the_audit_trail_csv_export_defuses_formula_cells(client, formula_reason):
    client.force_login(F.make_user(role=roles.AUDITOR))
    resp = client.get(reverse("certificates:audit_export", args=["csv"]))
    assert resp.status_code == 200
    body = b"".join(resp.streaming_content).decode("utf-8-sig")
    cells = [c for row in csv.reader(io.StringIO(body)) for c in row]
    assert "'" + FORMULA in cells
    assert not [c for c in cells if c[:1] in ("=", "+", "-", "@")]


def test_the_audit_command_csv_export_defuses_formula_cells(formula_reason):
    out = io.StringIO()
    call_command("export_audit", "--format", "csv", stdout=out)
    cells = [c for row in csv.reader(io.StringIO(out.getvalue())) for c in row]
    assert "'" + FORMULA in cells
    assert FORMULA not in cells
