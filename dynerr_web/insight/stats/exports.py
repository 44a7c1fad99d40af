"""What the statistics pages show, as tables, and those tables as CSV and XLSX.

The pages and the files are built from the same selector results; a table here is a section of
the page. CSV holds every table in turn (a title line, a header line, the rows, a blank line);
XLSX holds one sheet per table. Numbers are written unrounded (the page rounds for display),
times in UTC (ISO 8601 in CSV, naive UTC in XLSX, which has no time zones).
"""

from __future__ import annotations

import csv
import datetime as dt
import io
from dataclasses import dataclass

from django.utils.translation import gettext as _
from django.utils.translation import pgettext
from openpyxl import Workbook
from openpyxl.cell import Cell, WriteOnlyCell
from openpyxl.styles import Font
from openpyxl.utils import get_column_letter

from dynerr_web.core.exports import spreadsheet_safe

from .selectors import BatchDetail, Dashboard, DeviceHistory

__all__ = [
    "Table",
    "batch_tables",
    "dashboard_tables",
    "device_table",
    "device_tables",
    "to_csv",
    "to_xlsx",
]


def _failed() -> str:
    # "failed" of a verdict, not of a processing failure.
    return pgettext("verdict", "failed")


@dataclass(frozen=True)
class Table:
    """One section of a page: ``key`` names the XLSX sheet, ``title`` heads it."""

    key: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]


def _kv(key: str, title: str, pairs) -> Table:
    return Table(key, title, (_("figure"), _("value")), tuple(tuple(p) for p in pairs))


def _filter_table(f, labels: dict[str, str]) -> Table:
    names = {
        "device_model": _("device model"),
        "batch": _("batch"),
        "profile": _("profile"),
        "bench": _("bench"),
        "operator": _("operator"),
        "date_from": _("tested from"),
        "date_to": _("tested to"),
    }
    pairs = [(names[k], labels.get(k, v)) for k, v in f.as_query().items()]
    return _kv("filter", _("Filter"), pairs or [(_("filter"), _("none: every device"))])


def _summary_pairs(s) -> list[tuple]:
    return [
        (_("devices"), s.devices),
        (_("tested"), s.tested),
        (_("passed"), s.passed),
        (_failed(), s.failed),
        (_("no tolerance"), s.no_tolerance),
        (_("pending"), s.pending),
        (_("pass rate"), s.pass_rate),
        (_("runs"), s.runs.total),
        (_("runs counted"), s.runs.counting),
        (_("runs excluded (bench out of calibration or motion invalid)"), s.runs.excluded),
        (_("runs queued or running"), s.runs.in_progress),
        (_("runs whose analysis failed"), s.runs.failed_analysis),
    ]


def device_table(rows: list[dict]) -> Table:
    """One row per tested device of the filter, with its deciding run (the per-device sheet)."""
    return Table(
        "devices",
        _("Devices and their deciding runs"),
        (
            _("serial"),
            _("batch"),
            _("device model"),
            _("profile"),
            _("deciding run"),
            _("tested at (UTC)"),
            _("bench"),
            _("σ, °"),
            _("mean, °"),
            _("σ limit, °"),
            _("verdict"),
        ),
        tuple(
            (
                r["serial"],
                r["batch"],
                r["device_model"],
                r["profile"],
                r["run_id"],
                r["tested_at"],
                r["bench"],
                r["sigma"],
                r["mean"],
                r["sigma_limit"],
                r["verdict"] or _("pending"),
            )
            for r in rows
        ),
    )


def dashboard_tables(
    d: Dashboard, *, labels: dict[str, str] | None = None, devices: list[dict] | None = None
) -> list[Table]:
    """Every table of the dashboard, in page order, then the devices (`devices`: the rows of
    :func:`~dynerr_web.insight.stats.selectors.device_rows`) when given."""
    focus = d.focus.label if d.focus else "—"
    caps = {(c.device_model_id, c.profile_id): c for c in d.capability}
    h, c = d.histogram, d.control
    tables = [
        _filter_table(d.filter, labels or {}),
        _kv("summary", _("Devices"), _summary_pairs(d.summary)),
        Table(
            "groups",
            _("Per device model and profile"),
            (
                _("device model"),
                _("profile"),
                _("devices"),
                _("passed"),
                _failed(),
                _("no tolerance"),
                _("pass rate"),
                _("mean σ, °"),
                _("s of σ, °"),
                _("min σ, °"),
                _("max σ, °"),
                _("σ limit, °"),
                _("|mean| limit, °"),
                _("Cpk"),
                _("Cpk lower bound"),
                _("Cpk upper bound"),
                _("confidence"),
            ),
            tuple(
                (
                    g.device_model,
                    g.profile,
                    g.n,
                    g.passed,
                    g.failed,
                    g.no_tolerance,
                    g.pass_rate,
                    g.mean_sigma,
                    g.sd_sigma,
                    g.min_sigma,
                    g.max_sigma,
                    g.sigma_limit,
                    g.mean_limit,
                    caps[g.key].cpk,
                    caps[g.key].cpk_low,
                    caps[g.key].cpk_high,
                    caps[g.key].confidence,
                )
                for g in d.summary.groups
            ),
        ),
        Table(
            "histogram",
            _("σ distribution: %(group)s") % {"group": focus},
            (_("σ from, °"), _("σ below, °"), _("devices"), _("passed"), _failed()),
            tuple(
                (h.edges[i], h.edges[i + 1], h.counts[i], h.passed[i], h.failed[i])
                for i in range(len(h.counts))
            ),
        ),
        Table(
            "boxes",
            _("σ per batch: %(group)s") % {"group": focus},
            (
                _("batch"),
                _("devices"),
                _("min σ, °"),
                _("lower whisker, °"),
                _("Q1, °"),
                _("median, °"),
                _("Q3, °"),
                _("upper whisker, °"),
                _("max σ, °"),
                _("mean σ, °"),
            ),
            tuple(
                (
                    b.batch,
                    b.n,
                    b.minimum,
                    b.lower_whisker,
                    b.q1,
                    b.median,
                    b.q3,
                    b.upper_whisker,
                    b.maximum,
                    b.mean,
                )
                for b in d.boxes
            ),
        ),
        _kv(
            "control_limits",
            _("Control chart limits: %(group)s") % {"group": focus},
            [
                (_("devices in the chart"), c.n),
                (_("X̄, °"), c.xbar),
                (_("MR̄, °"), c.mr_bar),
                (_("UCL X = X̄ + 2.66·MR̄, °"), c.ucl_x),
                (_("LCL X = X̄ − 2.66·MR̄, °"), c.lcl_x),
                (_("UCL MR = 3.267·MR̄, °"), c.ucl_mr),
                (_("points beyond the X limits"), c.beyond_x),
                (_("points beyond the MR limit"), c.beyond_mr),
                (_("points drawn"), len(c.points)),
            ],
        ),
        Table(
            "control_points",
            _("Control chart points drawn (test order)"),
            (
                _("order"),
                _("run"),
                _("serial"),
                _("batch"),
                _("tested at (UTC)"),
                _("σ, °"),
                _("moving range, °"),
                _("beyond X limits"),
                _("beyond MR limit"),
            ),
            tuple(
                (
                    p.seq,
                    p.run_id,
                    p.serial,
                    p.batch,
                    p.tested_at,
                    p.sigma,
                    p.moving_range,
                    p.beyond_x,
                    p.beyond_mr,
                )
                for p in c.points
            ),
        ),
        Table(
            "failures",
            _("Failures by cause"),
            (
                _("cause"),
                _("key"),
                _("devices"),
                _("share of failures"),
                _("mean σ, °"),
                _("worst run"),
                _("worst serial"),
                _("worst σ, °"),
                _("findings of the worst run"),
            ),
            tuple(
                (
                    x.label,
                    x.key,
                    x.n,
                    x.share,
                    x.mean_sigma,
                    x.example_run_id,
                    x.example_serial,
                    x.example_sigma,
                    " | ".join(x.example_findings),
                )
                for x in d.failures
            ),
        ),
        Table(
            "benches",
            _("Bench by bench"),
            (
                _("device model"),
                _("profile"),
                _("bench"),
                _("runs"),
                _("mean σ, °"),
                _("s of σ, °"),
                _("passed runs"),
                _("failed runs"),
                _("pass rate"),
                _("Δ against all benches, %"),
                _("sea-trial σ, °"),
            ),
            tuple(
                (
                    b.device_model,
                    b.profile,
                    b.bench,
                    b.runs,
                    b.mean_sigma,
                    b.sd_sigma,
                    b.passed,
                    b.failed,
                    b.pass_rate,
                    b.delta_pct,
                    b.sea_sigma,
                )
                for b in d.benches
            ),
        ),
        Table(
            "sea_trials",
            _("Bench σ against sea-trial σ"),
            (
                _("device model"),
                _("profile"),
                _("devices"),
                _("bench mean σ, °"),
                _("sea trials"),
                _("sea-trial mean σ, °"),
                _("bench / sea"),
            ),
            tuple(
                (s.device_model, s.profile, s.bench_n, s.bench_sigma, s.sea_n, s.sea_sigma, s.ratio)
                for s in d.sea_trials
            ),
        ),
        Table(
            "batches",
            _("Batches"),
            (
                _("batch"),
                _("device model"),
                _("produced on"),
                _("devices"),
                _("tested"),
                _("passed"),
                _failed(),
                _("no tolerance"),
                _("pending"),
                _("pass rate"),
                _("mean σ, °"),
                _("s of σ, °"),
                _("max σ, °"),
            ),
            tuple(
                (
                    b.batch,
                    b.device_model,
                    b.produced_on,
                    b.devices,
                    b.tested,
                    b.passed,
                    b.failed,
                    b.no_tolerance,
                    b.pending,
                    b.pass_rate,
                    b.mean_sigma,
                    b.sd_sigma,
                    b.max_sigma,
                )
                for b in d.batches
            ),
        ),
    ]
    if devices is not None:
        tables.append(device_table(devices))
    return tables


def batch_tables(b: BatchDetail) -> list[Table]:
    """The batch page: the batch, its figures and every device."""
    batch = b.batch
    return [
        _kv(
            "batch",
            _("Batch"),
            [
                (_("batch"), batch.code),
                (_("device model"), str(batch.device_model)),
                (_("produced on"), batch.produced_on),
            ],
        ),
        _kv("summary", _("Devices"), _summary_pairs(b.summary)),
        Table(
            "devices",
            _("Devices of the batch"),
            (
                _("serial"),
                _("runs"),
                _("deciding run"),
                _("tested at (UTC)"),
                _("bench"),
                _("operator"),
                _("profile"),
                _("σ, °"),
                _("mean, °"),
                _("σ limit, °"),
                _("verdict"),
                _("verdict from"),
                _("certificate"),
                _("certificate verdict"),
            ),
            tuple(
                (
                    x.serial,
                    x.runs,
                    x.run_id,
                    x.tested_at,
                    x.bench,
                    x.operator,
                    x.profile,
                    x.sigma,
                    x.mean,
                    x.sigma_limit,
                    x.verdict or _("pending"),
                    x.verdict_source,
                    x.certificate_number,
                    x.certificate_verdict,
                )
                for x in b.devices
            ),
        ),
    ]


def device_tables(h: DeviceHistory) -> list[Table]:
    """The device page: the device, its runs and its certificates."""
    d = h.device
    return [
        _kv(
            "device",
            _("Device"),
            [
                (_("serial"), d.serial),
                (_("device model"), str(d.device_model)),
                (_("batch"), d.batch.code if d.batch else ""),
                (_("verdict"), h.verdict or _("pending")),
            ],
        ),
        Table(
            "runs",
            _("Runs"),
            (
                _("run"),
                _("tested at (UTC)"),
                _("bench"),
                _("operator"),
                _("profile"),
                _("method"),
                _("status"),
                _("σ, °"),
                _("mean, °"),
                _("motion valid"),
                _("bench in calibration"),
                _("counts"),
                _("deciding"),
                _("σ limit, °"),
                _("verdict"),
            ),
            tuple(
                (
                    r.run_id,
                    r.tested_at,
                    r.bench,
                    r.operator,
                    r.profile,
                    r.method,
                    r.status,
                    r.sigma,
                    r.mean,
                    r.motion_valid,
                    r.bench_in_calibration,
                    r.counts,
                    r.deciding,
                    r.sigma_limit,
                    r.verdict,
                )
                for r in h.runs
            ),
        ),
        Table(
            "certificates",
            _("Certificates"),
            (
                _("certificate"),
                _("state"),
                _("verdict"),
                _("run"),
                _("tolerance"),
                _("issued at (UTC)"),
                _("revoked at (UTC)"),
            ),
            tuple(
                (c.number, c.state, c.verdict, c.run_id, c.tolerance, c.issued_at, c.revoked_at)
                for c in h.certificates
            ),
        ),
    ]


# --------------------------------------------------------------------------------------------
# writers


def _csv_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # shortest text that reads back as the same float
    if isinstance(v, dt.datetime):
        return v.astimezone(dt.UTC).isoformat()
    if isinstance(v, dt.date):
        return v.isoformat()
    text = str(v)
    # A serial or name typed as "=HYPERLINK(…)" must not run as a formula in a spreadsheet
    # (OWASP CSV injection): such text is written with a leading apostrophe.
    return spreadsheet_safe(text)


def to_csv(tables: list[Table]) -> str:
    """Every table in turn: title line, header line, rows, then a blank line."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")
    for t in tables:
        w.writerow([t.title])
        w.writerow(t.columns)
        for row in t.rows:
            w.writerow([_csv_cell(v) for v in row])
        w.writerow([])
    # A BOM so spreadsheet programs read σ and ° as UTF-8.
    return "\ufeff" + buf.getvalue()


def _xlsx_cell(v, ws=None):
    if isinstance(v, dt.datetime):
        return v.astimezone(dt.UTC).replace(tzinfo=None)
    if v is None or isinstance(v, (bool, int, float, dt.date)):
        return v
    text = str(v)
    if ws is not None and text.startswith("="):
        # openpyxl stores a string starting with "=" as a formula; keep typed text as text.
        cell = WriteOnlyCell(ws, value=text)
        cell.data_type = "s"
        return cell
    return text


def _bold(ws, value, font) -> WriteOnlyCell:
    cell = WriteOnlyCell(ws, value=value)
    cell.font = font
    return cell


#: Number formats of the XLSX cells: degrees to a thousandth, shares as percentages.
DEGREES_FORMAT = "0.000"
SHARE_FORMAT = "0.0%"
DATETIME_FORMAT = "yyyy-mm-dd hh:mm"
DATE_FORMAT = "yyyy-mm-dd"


def _column_format(title: str) -> str | None:
    """The number format of a column from its heading: "…, °" degrees, a rate or share."""
    if title.endswith("°"):
        return DEGREES_FORMAT
    if title in (_("pass rate"), _("share of failures")):
        return SHARE_FORMAT
    return None


def _format_cell(ws, value, fmt: str | None):
    v = _xlsx_cell(value, ws)
    if isinstance(v, Cell):
        return v
    if isinstance(v, dt.datetime):
        fmt = DATETIME_FORMAT
    elif isinstance(v, dt.date):
        fmt = DATE_FORMAT
    elif isinstance(v, bool) or not isinstance(v, (int, float)):
        fmt = None
    if fmt is None:
        return v
    cell = WriteOnlyCell(ws, value=v)
    cell.number_format = fmt
    return cell


def _width(v) -> int:
    if v is None:
        return 0
    if isinstance(v, dt.datetime):
        return 16
    if isinstance(v, dt.date):
        return 10
    if isinstance(v, float):
        return 9
    return len(str(v))


def to_xlsx(tables: list[Table]) -> bytes:
    """One sheet per table (named by its key): title in row 1, header in row 2, then rows.

    The two heading rows are frozen; columns are as wide as their longest text (within 8…50
    characters); degrees show as 0.000, shares as 0.0 %, times as dates (UTC).
    """
    wb = Workbook(write_only=True)
    bold = Font(bold=True)
    for t in tables:
        ws = wb.create_sheet(title=t.key[:31])
        # A write-only sheet takes its panes and widths before the first row.
        ws.freeze_panes = "A3"
        for i, title in enumerate(t.columns):
            longest = max([len(str(title))] + [_width(r[i]) for r in t.rows if i < len(r)])
            ws.column_dimensions[get_column_letter(i + 1)].width = min(50, max(8, longest + 2))
        formats = [_column_format(str(c)) for c in t.columns]
        ws.append([_bold(ws, t.title, bold)])
        ws.append([_bold(ws, c, bold) for c in t.columns])
        for row in t.rows:
            ws.append(
                [
                    _format_cell(ws, v, formats[i] if i < len(formats) else None)
                    for i, v in enumerate(row)
                ]
            )
    buf = io.BytesIO()
    wb.save(buf)
    return buf.getvalue()
