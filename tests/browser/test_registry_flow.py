"""A QA lead registers a batch's devices from a spreadsheet in a real browser (Debian's
Chromium through Playwright): open the batch, upload an XLSX, see the preview with a bad row
refused, upload the corrected file, confirm, and see the devices in the batch; then correct one
device's firmware on its edit page."""

from __future__ import annotations

import io
import re

import openpyxl
import pytest

from dynerr_web.core import roles
from dynerr_web.registry.models import Device
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]


def _xlsx(path, rows) -> None:
    book = openpyxl.Workbook()
    sheet = book.active
    sheet.append(["serial", "firmware", "received_on"])
    for row in rows:
        sheet.append(row)
    buf = io.BytesIO()
    book.save(buf)
    path.write_bytes(buf.getvalue())


def test_a_lead_imports_a_batch_of_serials_and_sees_the_devices(
    live_server, browser, tmp_path, media_root
):
    lead = F.make_user(
        role=roles.QA_LEAD, username="lead-browser", first_name="Irina", last_name="Belova"
    )
    model = F.make_device_model(name="INC-7", manufacturer="Navtek")
    batch = F.make_batch(device_model=model, code="2026-01")
    F.make_device(device_model=model, batch=batch, serial="N001")
    bad = tmp_path / "bad.xlsx"
    _xlsx(bad, [["N001", "1.2", "2026-01-10"], ["N002", "1.2", "2026-01-10"]])
    good = tmp_path / "good.xlsx"
    _xlsx(good, [[f"N{i:03d}", "1.2", "2026-01-10"] for i in range(2, 14)])

    page = browser.new_page(viewport={"width": 1360, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", lead.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")

    page.goto(f"{live_server.url}/batches/{batch.pk}/")
    page.get_by_role("link", name="Import serial numbers").click()
    page.wait_for_url(re.compile(r"/batches/\d+/import/$"))

    # A serial already registered is named on its row; nothing can be confirmed.
    page.set_input_files("#id_file", str(bad))
    page.get_by_role("button", name="Preview the import").click()
    preview = page.locator("[data-table=import-preview]")
    preview.wait_for()
    assert "Serial N001 is already registered" in preview.locator("tr.flagged").inner_text()
    assert page.locator("input[name=payload]").count() == 0
    page.screenshot(path=str(tmp_path / "import-refused.png"), full_page=True)

    page.set_input_files("#id_file", str(good))
    page.get_by_role("button", name="Preview the import").click()
    page.get_by_role("button", name="Register 12 devices").click()
    page.wait_for_url(f"{live_server.url}/batches/{batch.pk}/")
    assert "12 devices registered in batch 2026-01." in page.inner_text("body")
    table = page.locator("[data-table=batch-devices]").inner_text()
    for i in range(1, 14):
        assert f"N{i:03d}" in table
    assert Device.objects.filter(batch=batch).count() == 13
    page.screenshot(path=str(tmp_path / "batch.png"), full_page=True)

    # Correct one device's firmware from its page.
    page.get_by_role("link", name="N005").click()
    page.get_by_role("link", name="Edit the device").click()
    page.fill("#id_firmware", "1.3")
    page.fill("#id_reason", "firmware read from the device")
    page.get_by_role("button", name="Save the changes").click()
    page.wait_for_url(re.compile(r"/devices/\d+/$"))
    assert Device.objects.get(serial="N005").firmware == "1.3"
    assert errors == []


def test_the_device_picker_finds_one_serial_among_hundreds(live_server, browser, media_root):
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-picker")
    model = F.make_device_model(name="INC-7", manufacturer="Navtek")
    batch = F.make_batch(device_model=model, code="2026-02")
    devices = [
        F.make_device(device_model=model, batch=batch, serial=f"P{i:04d}") for i in range(300)
    ]
    page = browser.new_page(viewport={"width": 1360, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", qa.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")
    page.goto(f"{live_server.url}/runs/new/")
    search = page.get_by_role("searchbox", name="Find a serial number or model")
    search.fill("p0123")
    # The one matching device is chosen; the others are hidden from the list.
    assert page.input_value("#id_device") == str(devices[123].pk)
    visible = page.eval_on_selector(
        "#id_device", "s => Array.from(s.options).filter(o => o.value && !o.hidden).length"
    )
    assert visible == 1
    search.fill("navtek p01")
    assert (
        page.eval_on_selector(
            "#id_device", "s => Array.from(s.options).filter(o => o.value && !o.hidden).length"
        )
        == 100
    )  # P0100 … P0199
    assert errors == []
