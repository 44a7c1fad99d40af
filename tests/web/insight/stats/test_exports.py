"""CSV and XLSX exports hold the page's numbers for the same filter (parsed back)."""

import csv
import datetime as dt
import io

import numpy as np
import pytest
from django.urls import reverse
from openpyxl import load_workbook

from .world import seed_group


def _csv_tables(text: str) -> dict[str, list[list[str]]]:
    """Sections of the export: title line, header line, rows; a blank line ends each."""
    assert text.startswith("\ufeff")
    out, rows = {}, list(csv.reader(io.StringIO(text[1:])))
    i = 0
    while i < len(rows):
        title, header = rows[i][0], rows[i + 1]
        j = i + 2
        while rows[j]:
            j += 1
        out[title] = [header, *rows[i + 2 : j]]
        i = j + 1
    return out


def _kv(table) -> dict[str, str]:
    return dict(table[1:])


@pytest.fixture
def data(world):
    rng = np.random.default_rng(21)
    s1 = rng.normal(0.35, 0.05, 30)
    s2 = rng.normal(0.45, 0.05, 20)
    seed_group(world, s1, batch=world.batch("E1"), bench=world.bench)
    seed_group(world, s2, batch=world.batch("E2"), bench=world.bench2)
    seed_group(world, [1.0, 1.2], batch=world.batch("E3", model=world.model2))
    return s1, s2


def test_csv_holds_the_dashboards_figures(manager_client, data):
    page = manager_client.get(reverse("stats:dashboard"))
    d = page.context["dash"]
    resp = manager_client.get(reverse("stats:dashboard_export", args=["csv"]))
    assert resp["Content-Type"].startswith("text/csv")
    assert "attachment" in resp["Content-Disposition"]
    t = _csv_tables(resp.content.decode("utf-8"))
    s = _kv(t["Devices"])
    assert (int(s["devices"]), int(s["tested"]), int(s["passed"]), int(s["failed"])) == (
        d.summary.devices,
        d.summary.tested,
        d.summary.passed,
        d.summary.failed,
    )
    assert float(s["pass rate"]) == d.summary.pass_rate
    groups = t["Per device model and profile"]
    cpk = {(r[0], r[1]): float(r[13]) for r in groups[1:] if r[13]}
    for c in d.capability:
        if c.cpk is not None:
            assert cpk[(c.device_model, c.profile)] == c.cpk  # repr round-trips exactly
    hist = next(v for k, v in t.items() if k.startswith("σ distribution"))
    assert [int(r[2]) for r in hist[1:]] == list(d.histogram.counts)
    limits = _kv(next(v for k, v in t.items() if k.startswith("Control chart limits")))
    assert float(limits["UCL X = X̄ + 2.66·MR̄, °"]) == d.control.ucl_x
    batches = {r[0]: r for r in t["Batches"][1:]}
    assert set(batches) == {"E1", "E2", "E3"}
    assert int(batches["E1"][4]) == 30


def test_csv_follows_the_filter(manager_client, world, data):
    s1, _s2 = data
    q = f"?bench={world.bench.pk}&device_model={world.model.pk}"
    page = manager_client.get(reverse("stats:dashboard") + q)
    t = _csv_tables(
        manager_client.get(reverse("stats:dashboard_export", args=["csv"]) + q).content.decode()
    )
    assert int(_kv(t["Devices"])["tested"]) == page.context["dash"].summary.tested == 30
    groups = t["Per device model and profile"]
    # Reference: numpy on the 30 σ of bench b1.
    assert float(groups[1][7]) == pytest.approx(s1.mean(), rel=1e-12)
    assert float(groups[1][8]) == pytest.approx(s1.std(ddof=1), rel=1e-9)
    assert _kv(t["Filter"])["bench"] == str(world.bench)


def test_xlsx_has_a_sheet_per_table_with_numbers(manager_client, world, data):
    page = manager_client.get(reverse("stats:dashboard") + f"?device_model={world.model.pk}")
    d = page.context["dash"]
    resp = manager_client.get(
        reverse("stats:dashboard_export", args=["xlsx"]) + f"?device_model={world.model.pk}"
    )
    wb = load_workbook(io.BytesIO(resp.content), read_only=True)
    assert {
        "summary",
        "groups",
        "histogram",
        "control_limits",
        "control_points",
        "benches",
        "batches",
        "failures",
        "boxes",
        "sea_trials",
        "filter",
    } <= set(wb.sheetnames)
    summary = {r[0]: r[1] for r in wb["summary"].iter_rows(min_row=3, values_only=True)}
    assert summary["tested"] == d.summary.tested == 50
    assert summary["pass rate"] == pytest.approx(d.summary.pass_rate, rel=1e-15)
    pts = list(wb["control_points"].iter_rows(min_row=3, values_only=True))
    assert len(pts) == len(d.control.points)
    # openpyxl writes 16 significant digits (Excel itself keeps 15).
    assert [p[5] for p in pts] == pytest.approx([p.sigma for p in d.control.points], rel=1e-15)
    assert isinstance(pts[0][4], dt.datetime)  # a real date cell, in UTC
    assert pts[0][4] == d.control.points[0].tested_at.astimezone(dt.UTC).replace(tzinfo=None)


def test_batch_and_device_exports_list_their_rows(manager_client, world, data):
    batch = world.batch("E9")
    runs = seed_group(world, [0.3, 0.6], batch=batch)
    world.device(batch)  # pending
    t = _csv_tables(
        manager_client.get(reverse("stats:batch_export", args=[batch.pk, "csv"])).content.decode()
    )
    rows = {r[0]: r for r in t["Devices of the batch"][1:]}
    assert len(rows) == 3
    assert rows[runs[0].device.serial][10] == "pass"
    assert rows[runs[1].device.serial][10] == "fail"
    assert "pending" in {r[10] for r in rows.values()}
    wb = load_workbook(
        io.BytesIO(
            manager_client.get(
                reverse("stats:device_export", args=[runs[1].device_id, "xlsx"])
            ).content
        )
    )
    (run_row,) = wb["runs"].iter_rows(min_row=3, values_only=True)
    assert run_row[7] == 0.6 and run_row[14] == "fail"


def test_an_unknown_format_is_not_found(manager_client, data):
    assert manager_client.get(reverse("stats:dashboard_export", args=["pdf"])).status_code == 404


def test_a_bad_filter_is_refused_with_the_reason(manager_client, data):
    resp = manager_client.get(
        reverse("stats:dashboard_export", args=["csv"]) + "?date_from=2025-05-01&date_to=2025-04-01"
    )
    assert resp.status_code == 400
    assert "before the start date" in resp.content.decode()
