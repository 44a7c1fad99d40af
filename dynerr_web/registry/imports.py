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
from collections.abc import Generator
from dataclasses import dataclass, field
from typing import cast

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


def _cells_csv(data: bytes) -> Generator[list[str], None, None]:
    """The CSV's rows, one at a time (the caller stops at the row limit)."""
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
    yield from csv.reader(io.StringIO(text), dialect)


_NS_MAIN = "{http://schemas.openxmlformats.org/spreadsheetml/2006/main}"
_NS_REL = "{http://schemas.openxmlformats.org/officeDocument/2006/relationships}"


def _xlsx_rows_beyond(data: bytes, limit: int) -> bool:
    """Whether the workbook's first sheet has more than `limit` rows holding a value, read by
    streaming its XML and stopping at the limit — before openpyxl, which reads the whole
    shared-strings table when it opens a workbook (a 300 000-row sheet: most of the 27 s)."""
    import posixpath
    import zipfile
    from xml.etree import ElementTree as ET

    # The stdlib parser, as openpyxl's own without defusedxml: expat ≥ 2.4 refuses entity
    # expansion bombs and ElementTree resolves no external entity.
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            book = ET.fromstring(z.read("xl/workbook.xml"))  # noqa: S314
            first = book.find(f"{_NS_MAIN}sheets/{_NS_MAIN}sheet")
            rels = ET.fromstring(z.read("xl/_rels/workbook.xml.rels"))  # noqa: S314
            rid = first.get(f"{_NS_REL}id") if first is not None else None
            # every OOXML Relationship carries a Target
            target = cast(
                str,
                next(
                    (r.get("Target") for r in rels if r.get("Id") == rid), "worksheets/sheet1.xml"
                ),
            )
            path = target.lstrip("/") if target.startswith("/") else posixpath.join("xl", target)
            n = 0
            with z.open(path) as fh:
                for _event, el in ET.iterparse(fh):  # noqa: S314
                    if el.tag == f"{_NS_MAIN}row":
                        if any(
                            c.find(f"{_NS_MAIN}v") is not None
                            or c.find(f"{_NS_MAIN}is") is not None
                            for c in el
                        ):
                            n += 1
                            if n > limit:
                                return True
                        el.clear()
    except (KeyError, OSError, ValueError, zipfile.BadZipFile, ET.ParseError):
        return False  # not a workbook we can pre-read: openpyxl words the refusal
    return False


def _cells_xlsx(data: bytes) -> Generator[list[str], None, None]:
    """The first sheet's rows, one at a time: openpyxl's read-only mode parses the sheet's
    XML as it is iterated, so stopping at the row limit does not read the rest; a sheet
    longer than the limit is refused before openpyxl opens it (:func:`_xlsx_rows_beyond`)."""
    import openpyxl

    if _xlsx_rows_beyond(data, MAX_ROWS + 1):  # + 1: the header row
        raise _too_many()

    try:
        book = openpyxl.load_workbook(io.BytesIO(data), read_only=True, data_only=True)
    except Exception as err:  # openpyxl raises zipfile/KeyError/InvalidFileException
        raise ValidationError(
            _("The file is not a readable XLSX workbook (%(err)s).") % {"err": type(err).__name__},
            code="import_not_xlsx",
        ) from err
    try:
        for values in book.worksheets[0].iter_rows(values_only=True):
            yield [_xlsx_text(v) for v in values]
    finally:
        book.close()


def _xlsx_text(v) -> str:
    if v is None:
        return ""
    if isinstance(v, dt.datetime):
        return v.date().isoformat()
    if isinstance(v, dt.date):
        return v.isoformat()
    if isinstance(v, float) and v.is_integer():
        return str(int(v))  # a serial typed as a number: 1042.0 → "1042"
    return str(v)


def _too_many() -> ValidationError:
    return ValidationError(
        _("The file has more than %(max)d rows; at most %(max)d are imported at once.")
        % {"max": MAX_ROWS},
        code="import_too_many",
    )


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
    # Streamed: the rows are read one at a time and reading stops at the row limit, so a
    # 300 000-row file costs what MAX_ROWS rows cost.
    numbered = (
        (i, [c.strip() for c in row])
        for i, row in enumerate(cells, start=1)
        if any(c.strip() for c in row)
    )
    first = next(numbered, None)
    if first is None:
        raise ValidationError(_("The file has no rows."), code="import_empty")
    first_line, header = first
    columns: dict[str, int] = {}
    for idx, text in enumerate(header):
        for key, names in _HEADERS.items():
            if text.lower() in names and key not in columns:
                columns[key] = idx
    no_header = ValidationError(
        _(
            "Line %(line)d: no header naming the columns (expected “serial”, and "
            "optionally “firmware” and “received_on”; found %(found)s)."
        )
        % {"line": first_line, "found": ", ".join(h for h in header if h) or "—"},
        code="import_no_serial_column",
    )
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
        body: list[tuple[int, list[str]]] = []
        headerless = False
    elif len(header) == 1:
        columns = {"serial": 0}  # one column of serials, no header
        body = [first]
        headerless = True
    else:
        raise no_header
    for line, row in numbered:
        if headerless and len(row) > 1:  # a wider row: not one column of serials after all
            cells.close()
            raise no_header
        body.append((line, row))
        if len(body) > MAX_ROWS:
            cells.close()  # stop reading (closes the workbook)
            raise _too_many()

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
