"""The statistics pages write the tolerance as the certificate does, in the page's number
format; the XLSX export has number formats, frozen headings, widths and a device sheet."""

import io
import json

import pytest
from django.urls import reverse
from django.utils import translation
from openpyxl import load_workbook

from dynerr_web.insight.stats.plots import device_plot_data, limit_texts, separators
from dynerr_web.insight.stats.selectors import device_history

from .world import seed_group


@pytest.fixture
def k2(world):
    # The world's IN-1 tolerance bounds k·σ by L = 1.00° with k = 2: σ limit = L/k = 0.500°.
    world.tolerance.sigma_limit_deg = 1.0
    world.tolerance.sigma_factor = 2.0
    world.tolerance.save()
    return seed_group(world, [0.30, 0.40, 0.45, 0.60], batch=world.batch("W1"))


def test_limit_texts_state_k_sigma_and_l_over_k():
    # Truth: L/k = 1.0/2.0 = 0.5, written to three significant figures.
    with translation.override("en"):
        assert limit_texts(1.0, 2.0, 0.5) == ("k·σ ≤ 1.00° (k = 2.00)", "σ limit = L/k = 0.500°")
        assert limit_texts(None, None, 0.5) == ("", "σ limit = 0.500°")
        assert limit_texts(None, None, None) == ("", "")


def test_russian_limit_texts_use_the_decimal_comma():
    with translation.override("ru"):
        tolerance, sigma_text = limit_texts(1.0, 2.0, 0.5)
        assert "1,00°" in tolerance and "2,00" in tolerance
        assert "0,500°" in sigma_text and "." not in sigma_text
        assert separators() == ", "
    with translation.override("en"):
        assert separators() == ".,"


def test_dashboard_writes_the_tolerance_like_the_certificate(manager_client, world, k2):
    page = manager_client.get(reverse("stats:dashboard") + f"?device_model={world.model.pk}")
    html = page.content.decode()
    assert "k·σ ≤ 1.00° (k = 2.00)" in html
    assert "σ limit = L/k = 0.500°" in html
    data = page.context["plot_data"]
    assert data["limit"] == pytest.approx(0.5, rel=1e-12)  # L/k
    assert data["limit_short"] == "σ limit = L/k = 0.500°"
    assert data["separators"] == ".,"


def test_russian_dashboard_plot_data_has_decimal_commas(manager_client, world, k2):
    with translation.override("ru"):
        page = manager_client.get(
            reverse("stats:dashboard") + f"?device_model={world.model.pk}",
            HTTP_ACCEPT_LANGUAGE="ru",
        )
    data = page.context["plot_data"]
    assert data["separators"] == ", "
    assert "0,500°" in data["limit_short"]
    # X̄ of 0.30, 0.40, 0.45, 0.60 is 0.4375 → "0,438" (three significant figures).
    assert data["control"]["texts"]["xbar"] == "0,438"
    embedded = page.content.decode()
    assert json.dumps(data["separators"]) in embedded


def test_one_point_device_chart_carries_its_date(world):
    # One counting run: the JS widens a sub-2-day span to ± 3 days of whole-day ticks.
    runs = seed_group(world, [0.3], batch=world.batch("W2"))
    data = device_plot_data(device_history(runs[0].device.pk))
    assert len(data["runs"]["tested_at"]) == 1
    assert data["runs"]["tested_at"][0].startswith(str(runs[0].tested_at.date()))


def test_xlsx_has_number_formats_frozen_headings_widths_and_a_device_sheet(
    manager_client, world, k2
):
    resp = manager_client.get(
        reverse("stats:dashboard_export", args=["xlsx"]) + f"?device_model={world.model.pk}"
    )
    wb = load_workbook(io.BytesIO(resp.content))
    groups = wb["groups"]
    assert groups.freeze_panes == "A3"
    header = [c.value for c in groups[2]]
    row = groups[3]
    assert row[header.index("mean σ, °")].number_format == "0.000"
    assert row[header.index("pass rate")].number_format == "0.0%"
    assert groups.column_dimensions["A"].width >= len("device model")
    devices = wb["devices"]
    assert devices.freeze_panes == "A3"
    head = [c.value for c in devices[2]]
    rows = list(devices.iter_rows(min_row=3))
    # Truth: the four devices seeded, each with its one run's σ.
    assert len(rows) == 4
    sigmas = sorted(r[head.index("σ, °")].value for r in rows)
    assert sigmas == pytest.approx([0.30, 0.40, 0.45, 0.60], abs=1e-12)
    assert [r[head.index("σ limit, °")].value for r in rows] == pytest.approx([0.5] * 4)
    assert rows[0][head.index("tested at (UTC)")].number_format == "yyyy-mm-dd hh:mm"
    verdicts = sorted(r[head.index("verdict")].value for r in rows)
    assert verdicts == ["fail", "pass", "pass", "pass"]  # 0.60 > 0.500
