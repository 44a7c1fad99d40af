"""Reading a batch's serial numbers from a spreadsheet (CSV or XLSX) and checking each row.

The file has a header row naming its columns — ``serial`` (required), ``firmware`` and
``received_on`` (``YYYY-MM-DD``), English or Russian names, any case — or a single column of
serials without a header. Nothing is written here: :func:`read_rows` parses, :func:`check_rows`
gives every row its errors (empty, too long, repeated in the file, already registered for the
model, a date that is not a date), and the page shows them before anything is imported.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
from dataclasses import dataclass, field

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

__all__ = ["MAX_ROWS", "ImportRow", "check_rows", "read_rows"]

MAX_ROWS = 5000
SERIAL_MAX = 60

_HEADERS = {
    "serial": {
        "serial",
        "serial number",
        "serial_number",
        "s/n",
        "sn",
        "serial no",
        "серийный номер",
        "заводской номер",
        "номер",
    },
    "firmware": {"firmware", "fw", "firmware version", "прошивка", "версия по"},
    "received_on": {
        "received_on",
        "received on",
        "received",
        "date received",
        "дата поступления",
        "поступил",
    },
}


@dataclass
class ImportRow:
    """One data row of the file: its 1-based line (row) number and what it says."""

    line: int
    serial: str
    firmware: str = ""
    received_on: dt.date | None = None
    received_text: str = ""
    errors: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "line": self.line,
            "serial": self.serial,
            "firmware": self.firmware,
            "received_on": self.received_on.isoformat() if self.received_on else None,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ImportRow:
        day = d.get("received_on")
        return cls(
            line=int(d["line"]),
            serial=str(d["serial"]),
            firmware=str(d.get("firmware") or ""),
            received_on=dt.date.fromisoformat(day) if day else None,
        )


def _cells_csv(data: bytes) -> list[list[str]]:
    for enc in ("utf-8-sig", "cp1251"):
        try:
            text = data.decode(enc)
            break
        except UnicodeDecodeError:
            continue
    else:  # pragma: no cover - cp1251 decodes every byte
        raise ValidationError(
            _("The file is neither UTF-8 nor Windows-1251 text."), code="import_encoding"
        )
    sample = text[:4096]
    try:
        dialect = csv.Sniffer().sniff(sample, delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    return list(csv.reader(io.StringIO(text), dialect))


def _cells_xlsx(data: bytes) -> list[list[str]]:
    import openpyxl

    try:
        book = openpyxl.load_workbook(io.BytesIO(data), read_only=True, data_only=True)
    except Exception as err:  # openpyxl raises zipfile/KeyError/InvalidFileException
        raise ValidationError(
            _("The file is not a readable XLSX workbook (%(err)s).") % {"err": type(err).__name__},
            code="import_not_xlsx",
        ) from err
    sheet = book.worksheets[0]
    rows = []
    for values in sheet.iter_rows(values_only=True):
        cells = []
        for v in values:
            if v is None:
                cells.append("")
            elif isinstance(v, dt.datetime):
                cells.append(v.date().isoformat())
            elif isinstance(v, dt.date):
                cells.append(v.isoformat())
            elif isinstance(v, float) and v.is_integer():
                cells.append(str(int(v)))  # a serial typed as a number: 1042.0 → "1042"
            else:
                cells.append(str(v))
        rows.append(cells)
    book.close()
    return rows


def read_rows(data: bytes, *, name: str) -> list[ImportRow]:
    """Parse a CSV/XLSX serial list into rows (no checks against the database).

    Raises
    ------
    ValidationError
        ``import_not_xlsx``, ``import_empty``, ``import_no_serial_column`` or
        ``import_too_many`` for a file that cannot be read as a serial list at all.
    """
    is_xlsx = name.lower().endswith((".xlsx", ".xlsm")) or data[:2] == b"PK"
    cells = _cells_xlsx(data) if is_xlsx else _cells_csv(data)
    numbered = [
        (i, [c.strip() for c in row])
        for i, row in enumerate(cells, start=1)
        if any(c.strip() for c in row)
    ]
    if not numbered:
        raise ValidationError(_("The file has no rows."), code="import_empty")
    first_line, header = numbered[0]
    columns: dict[str, int] = {}
    for idx, text in enumerate(header):
        for key, names in _HEADERS.items():
            if text.lower() in names and key not in columns:
                columns[key] = idx
    if columns:
        if "serial" not in columns:
            raise ValidationError(
                _(
                    "Line %(line)d: no serial number column (expected a column named "
                    "“serial”; found %(found)s)."
                )
                % {"line": first_line, "found": ", ".join(h for h in header if h) or "—"},
                code="import_no_serial_column",
            )
        body = numbered[1:]
    elif max(len(r) for _i, r in numbered) == 1:
        columns = {"serial": 0}  # one column of serials, no header
        body = numbered
    else:
        raise ValidationError(
            _(
                "Line %(line)d: no header naming the columns (expected “serial”, and "
                "optionally “firmware” and “received_on”; found %(found)s)."
            )
            % {"line": first_line, "found": ", ".join(h for h in header if h) or "—"},
            code="import_no_serial_column",
        )
    if len(body) > MAX_ROWS:
        raise ValidationError(
            _("The file has %(n)d rows; at most %(max)d are imported at once.")
            % {"n": len(body), "max": MAX_ROWS},
            code="import_too_many",
        )

    def cell(row, key):
        i = columns.get(key)
        return row[i] if i is not None and i < len(row) else ""

    out = []
    for line, row in body:
        item = ImportRow(
            line=line,
            serial=cell(row, "serial"),
            firmware=cell(row, "firmware"),
            received_text=cell(row, "received_on"),
        )
        if item.received_text:
            try:
                item.received_on = dt.date.fromisoformat(item.received_text[:10])
            except ValueError:
                item.errors.append(
                    _("“%(text)s” is not a date (expected YYYY-MM-DD).")
                    % {"text": item.received_text}
                )
        out.append(item)
    return out


def check_rows(rows: list[ImportRow], *, device_model) -> list[ImportRow]:
    """Add each row's errors against the file itself and the registered devices (one query)."""
    from .models import Device

    taken = set(
        Device.objects.filter(
            device_model=device_model, serial__in=[r.serial for r in rows if r.serial]
        ).values_list("serial", flat=True)
    )
    seen: dict[str, int] = {}
    for row in rows:
        if not row.serial:
            row.errors.append(_("The serial number is empty."))
        elif len(row.serial) > SERIAL_MAX:
            row.errors.append(
                _("The serial number is longer than %(n)d characters.") % {"n": SERIAL_MAX}
            )
        elif row.serial in seen:
            row.errors.append(
                _("Serial %(serial)s is repeated (first on line %(line)d).")
                % {"serial": row.serial, "line": seen[row.serial]}
            )
        elif row.serial in taken:
            row.errors.append(
                _("Serial %(serial)s is already registered for %(model)s.")
                % {"serial": row.serial, "model": device_model}
            )
        if len(row.firmware) > 60:
            row.errors.append(_("The firmware is longer than 60 characters."))
        if row.serial and row.serial not in seen:
            seen[row.serial] = row.line
    return rows
