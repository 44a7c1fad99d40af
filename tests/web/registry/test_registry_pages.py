"""Registry pages of the QA leads: create and edit devices, models, batches and benches through
the audited services; import a batch's serials from CSV/XLSX with a preview and per-row
errors; print a batch's QR sticker sheet."""

from __future__ import annotations

import datetime as dt
import io
import math

import openpyxl
import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse
from pypdf import PdfReader

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.benches.models import Bench
from dynerr_web.registry import services
from dynerr_web.registry.labels import COLS, ROWS
from dynerr_web.registry.models import Device, DeviceModel, ProductionBatch
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def lead(client):
    user = F.make_user(role=roles.QA_LEAD, first_name="Irina", last_name="Belova")
    client.force_login(user)
    return user


def _entries(model: str, pk) -> list[AuditEntry]:
    return list(AuditEntry.objects.filter(model=model, object_pk=str(pk)).order_by("seq"))


def test_a_lead_corrects_a_devices_firmware_and_the_trail_names_who_and_why(client, lead):
    device = F.make_device(batch=F.make_batch())
    device_update_url = reverse("devices:device_edit", args=[device.pk])
    assert device_update_url == f"/devices/{device.pk}/edit/"
    resp = client.post(
        device_update_url,
        {
            "batch": device.batch_id,
            "firmware": "2.4.1",
            "received_on": "2025-04-02",
            "reason": "firmware was wrong on DYN-2026-0012",
        },
    )
    assert resp.status_code == 302
    assert resp["Location"] == reverse("devices:device_detail", args=[device.pk])
    device.refresh_from_db()
    assert (device.firmware, device.received_on) == ("2.4.1", dt.date(2025, 4, 2))
    last = _entries("devices.device", device.pk)[-1]
    assert last.action == "update" and last.actor == lead
    assert last.reason == "firmware was wrong on DYN-2026-0012"
    assert last.changes["firmware"] == ["", "2.4.1"]


def test_the_device_page_offers_the_edit_link_to_leads_only(client, lead, user_factory):
    device = F.make_device()
    link = f'href="{reverse("devices:device_edit", args=[device.pk])}"'
    assert link in client.get(reverse("devices:device_detail", args=[device.pk])).content.decode()
    client.force_login(user_factory(role=roles.QA_OPERATOR))
    assert (
        link not in client.get(reverse("devices:device_detail", args=[device.pk])).content.decode()
    )


def test_an_unchanged_edit_form_says_nothing_was_changed(client, lead):
    device = F.make_device()
    before = AuditEntry.objects.count()
    resp = client.post(reverse("devices:device_edit", args=[device.pk]), {"firmware": ""})
    assert resp.status_code == 200
    assert "Nothing was changed." in resp.content.decode()
    assert AuditEntry.objects.count() == before


def test_a_batch_of_another_model_is_refused_with_a_code(lead):
    device = F.make_device()
    other = F.make_batch()
    with pytest.raises(ValidationError) as err:
        services.device_update(device=device, batch=other, user=lead)
    assert err.value.error_dict["batch"][0].code == "batch_of_other_model"


def test_a_taken_serial_is_shown_on_the_form_and_nothing_is_created(client, lead):
    device = F.make_device()
    n = Device.objects.count()
    resp = client.post(
        reverse("devices:device_new"),
        {"device_model": device.device_model_id, "serial": device.serial},
    )
    assert resp.status_code == 200
    assert "already exists" in resp.content.decode()
    assert Device.objects.count() == n


def test_leads_create_a_model_a_batch_and_a_device_from_the_pages(client, lead):
    dtype = F.make_device_type()
    resp = client.post(
        reverse("devices:model_new"),
        {
            "device_type": dtype.pk,
            "manufacturer": "Azimut",
            "name": "GC-7",
            "resolution_deg": "0.01",
        },
    )
    assert resp.status_code == 302
    model = DeviceModel.objects.get(manufacturer="Azimut", name="GC-7")
    assert model.resolution_deg == pytest.approx(0.01)
    resp = client.post(
        reverse("devices:batch_new"),
        {"device_model": model.pk, "code": "GC7-2026-01", "produced_on": "2026-01-15"},
    )
    batch = ProductionBatch.objects.get(code="GC7-2026-01")
    assert resp["Location"] == reverse("devices:batch_detail", args=[batch.pk])
    resp = client.post(
        reverse("devices:device_new"),
        {"device_model": model.pk, "serial": " 7001 ", "batch": batch.pk},
    )
    device = Device.objects.get(device_model=model, serial="7001")
    assert device.batch == batch
    for name, obj in (
        ("devices.devicemodel", model),
        ("devices.productionbatch", batch),
        ("devices.device", device),
    ):
        (created,) = _entries(name, obj.pk)
        assert created.action == "create" and created.actor == lead


def test_a_negative_resolution_is_refused_on_the_model_edit_page(client, lead):
    model = F.make_device_model()
    resp = client.post(
        reverse("devices:model_edit", args=[model.pk]),
        {"manufacturer": model.manufacturer, "name": model.name, "resolution_deg": "-0.1"},
    )
    assert resp.status_code == 200
    assert "Must not be negative." in resp.content.decode()
    model.refresh_from_db()
    assert model.resolution_deg is None


def test_a_bench_is_registered_and_its_calibration_edited(client, lead):
    data = {
        "code": "roll-9",
        "name": "Roll bench 9",
        "axis": "roll",
        "max_angle_deg": "30",
        "max_rate_dps": "60",
        "max_accel_dps2": "200",
        "f_min_hz": "0.01",
        "f_max_hz": "2",
        "reference_sensor": "encoder",
        "calibration_due": "2027-06-01",
        "ref_uncertainty_k": "2",
    }
    assert client.post(reverse("benches:bench_new"), data).status_code == 302
    bench = Bench.objects.get(code="roll-9")
    edit = {k: v for k, v in data.items() if k not in ("code", "axis")}
    # A range that ends below its start is the service's refusal, shown at the field.
    resp = client.post(
        reverse("benches:bench_edit", args=[bench.pk]), {**edit, "f_max_hz": "0.005"}
    )
    assert "The frequency range must end above where it starts." in resp.content.decode()
    resp = client.post(
        reverse("benches:bench_edit", args=[bench.pk]),
        {**edit, "calibration_due": "2027-12-01", "reason": "recalibrated"},
    )
    assert resp.status_code == 302
    bench.refresh_from_db()
    assert bench.calibration_due == dt.date(2027, 12, 1)
    assert _entries("benches.bench", bench.pk)[-1].reason == "recalibrated"


# ---- serial import ----------------------------------------------------------------------------


def _upload(client, batch, name: str, content: bytes):
    return client.post(
        reverse("devices:batch_import", args=[batch.pk]), {"file": F.uploaded(name, content)}
    )


def test_the_preview_names_each_bad_row_and_imports_nothing(client, lead):
    batch = F.make_batch()
    F.make_device(batch=batch, serial="A-100")
    csv = (
        "serial;firmware;received_on\n"
        "A-101;1.0;2026-01-10\n"  # line 2: fine
        "A-100;1.0;2026-01-10\n"  # line 3: already registered
        "A-101;1.0;2026-01-10\n"  # line 4: repeated (first on line 2)
        ";1.0;\n"  # line 5: empty serial
        "A-102;1.0;10.01.2026\n"
    )  # line 6: not an ISO date
    n = Device.objects.count()
    resp = _upload(client, batch, "serials.csv", csv.encode())
    html = resp.content.decode()
    assert resp.status_code == 200
    assert "4 rows have errors" in html
    assert "Serial A-100 is already registered for" in html
    assert "Serial A-101 is repeated (first on line 2)." in html
    assert "The serial number is empty." in html
    assert "“10.01.2026” is not a date (expected YYYY-MM-DD)." in html
    assert 'name="payload"' not in html  # no confirm button while a row is wrong
    assert Device.objects.count() == n


def test_a_clean_csv_is_previewed_then_registered_with_one_audit_entry_per_device(client, lead):
    batch = F.make_batch()
    serials = [f"K{i:04d}" for i in range(1, 31)]
    csv = "Serial Number,Firmware\n" + "".join(f"{s},3.2\n" for s in serials)
    resp = _upload(client, batch, "k.csv", csv.encode())
    html = resp.content.decode()
    assert "Register 30 devices" in html
    assert Device.objects.filter(batch=batch).count() == 0
    payload = resp.context["confirm_form"].initial["payload"]
    before = AuditEntry.objects.filter(model="devices.device").count()
    resp = client.post(reverse("devices:batch_import", args=[batch.pk]), {"payload": payload})
    assert resp.status_code == 302
    got = list(
        Device.objects.filter(batch=batch).order_by("serial").values_list("serial", "firmware")
    )
    assert got == [(s, "3.2") for s in serials]
    # One audited insert per device (never a bulk write the capture layer would flag).
    assert AuditEntry.objects.filter(model="devices.device").count() - before == 30
    # Confirming twice imports nothing more: the serials are now taken.
    resp = client.post(reverse("devices:batch_import", args=[batch.pk]), {"payload": payload})
    assert resp.status_code == 200
    html = resp.content.decode()
    assert "Line 2 (K0001):" in html and "already exists" in html
    assert "Nothing was imported." in html
    assert Device.objects.filter(batch=batch).count() == 30


def test_an_xlsx_with_numeric_serials_and_dates_is_read_as_typed(client, lead):
    batch = F.make_batch()
    book = openpyxl.Workbook()
    sheet = book.active
    sheet.append(["Серийный номер", "Прошивка", "Дата поступления"])
    sheet.append([1042, "1.7", dt.datetime(2026, 2, 3)])
    sheet.append([1043, "1.7", None])
    buf = io.BytesIO()
    book.save(buf)
    resp = _upload(client, batch, "batch.xlsx", buf.getvalue())
    rows = resp.context["rows"]
    assert [(r.line, r.serial, r.firmware, r.received_on, r.errors) for r in rows] == [
        (2, "1042", "1.7", dt.date(2026, 2, 3), []),
        (3, "1043", "1.7", None, []),
    ]


def test_a_file_without_a_serial_column_is_refused_naming_the_line(client, lead):
    batch = F.make_batch()
    resp = _upload(client, batch, "x.csv", b"model,firmware\nA,1\n")
    assert "Line 1: no serial number column" in resp.content.decode()


def test_an_altered_preview_is_refused(client, lead):
    batch = F.make_batch()
    resp = _upload(client, batch, "k.csv", b"serial\nQ1\n")
    payload = resp.context["confirm_form"].initial["payload"]
    resp = client.post(
        reverse("devices:batch_import", args=[batch.pk]), {"payload": payload[:-3] + "abc"}
    )
    assert "The preview has expired or was altered" in resp.content.decode()
    assert not Device.objects.filter(batch=batch).exists()


# ---- labels -----------------------------------------------------------------------------------


def test_the_label_sheet_has_one_label_per_device_with_its_page_address(client, lead):
    batch = F.make_batch()
    devices = [F.make_device(batch=batch, serial=f"L{i:03d}") for i in range(30)]
    resp = client.get(reverse("devices:batch_labels", args=[batch.pk]))
    assert resp.status_code == 200 and resp["Content-Type"] == "application/pdf"
    pdf = PdfReader(io.BytesIO(resp.content))
    # 30 labels on sheets of 3 × 8 = 24: two pages (the count is the truth).
    assert len(pdf.pages) == math.ceil(30 / (COLS * ROWS)) == 2
    text = "".join(p.extract_text() for p in pdf.pages)
    for d in devices:
        assert d.serial in text
        assert f"/devices/{d.pk}/" in text


@pytest.mark.parametrize("role", [roles.MANAGER, roles.AUDITOR, roles.QA_OPERATOR])
def test_non_leads_see_no_registry_write_links(client, role):
    batch = F.make_batch()
    device = F.make_device(batch=batch)
    client.force_login(F.make_user(role=role))
    links = [
        reverse("devices:device_new"),
        reverse("devices:device_edit", args=[device.pk]),
        reverse("devices:batch_new"),
        reverse("devices:batch_edit", args=[batch.pk]),
        reverse("devices:batch_import", args=[batch.pk]),
        reverse("devices:model_new"),
        reverse("benches:bench_new"),
    ]
    for page in (
        reverse("devices:device_list"),
        reverse("devices:device_detail", args=[device.pk]),
        reverse("devices:batch_list"),
        reverse("devices:batch_detail", args=[batch.pk]),
        reverse("devices:model_list"),
        reverse("benches:bench_list"),
    ):
        html = client.get(page).content.decode()
        for link in links:
            assert f'href="{link}' not in html, (role, page, link)
    labels = f'href="{reverse("devices:batch_labels", args=[batch.pk])}"'
    html = client.get(reverse("devices:batch_detail", args=[batch.pk])).content.decode()
    assert (labels in html) == (role == roles.QA_OPERATOR)  # QA staff print the stickers


def test_a_lead_chooses_the_models_run_rules_and_an_edit_without_them_keeps_them(client, lead):
    model = F.make_device_model()
    assert model.control_rules == "western_electric"  # the default
    url = reverse("devices:model_edit", args=[model.pk])
    resp = client.post(
        url,
        {
            "manufacturer": model.manufacturer,
            "name": model.name,
            "control_rules": "nelson",
            "reason": "customer asks for Nelson",
        },
    )
    assert resp.status_code == 302
    model.refresh_from_db()
    assert model.control_rules == "nelson"
    client.post(url, {"manufacturer": model.manufacturer, "name": model.name, "reason": "x"})
    model.refresh_from_db()
    assert model.control_rules == "nelson"
