"""A spreadsheet import is streamed and stops at the row limit (issue 19 item 7: a
300 000-row XLSX held a thread 27 s): the reader pulls at most MAX_ROWS + 2 rows from the
file however long it is, and the refusal names the limit with its code."""

from __future__ import annotations

import io
import time

import openpyxl
import pytest
from django.core.exceptions import ValidationError

from dynerr_web.registry import imports


def _xlsx(n_rows: int) -> bytes:
    book = openpyxl.Workbook(write_only=True)
    sheet = book.create_sheet()
    sheet.append(["serial", "firmware"])
    for k in range(n_rows):
        sheet.append([f"SN-{k:06d}", "1.0"])
    out = io.BytesIO()
    book.save(out)
    return out.getvalue()


def _counting(monkeypatch, name):
    pulled = {"rows": 0}
    real = getattr(imports, name)

    def counted(data):
        for row in real(data):
            pulled["rows"] += 1
            yield row

    monkeypatch.setattr(imports, name, counted)
    return pulled


def test_a_long_xlsx_is_read_only_up_to_the_limit(monkeypatch):
    monkeypatch.setattr(imports, "MAX_ROWS", 50)
    data = _xlsx(5000)
    pulled = _counting(monkeypatch, "_cells_xlsx")
    with pytest.raises(ValidationError) as exc:
        imports.read_rows(data, name="batch.xlsx")
    assert exc.value.code == "import_too_many" and "50" in exc.value.messages[0]
    assert pulled["rows"] == 0  # refused by the streamed pre-count before openpyxl


def test_a_long_csv_is_read_only_up_to_the_limit(monkeypatch):
    monkeypatch.setattr(imports, "MAX_ROWS", 50)
    data = ("serial\n" + "".join(f"SN-{k}\n" for k in range(100_000))).encode()
    pulled = _counting(monkeypatch, "_cells_csv")
    with pytest.raises(ValidationError) as exc:
        imports.read_rows(data, name="batch.csv")
    assert exc.value.code == "import_too_many"
    assert pulled["rows"] == 52


def test_a_file_at_the_limit_is_read_whole_with_its_rows(monkeypatch):
    monkeypatch.setattr(imports, "MAX_ROWS", 50)
    rows = imports.read_rows(_xlsx(50), name="batch.xlsx")
    assert [r.serial for r in rows] == [f"SN-{k:06d}" for k in range(50)]
    assert rows[0].line == 2 and rows[-1].line == 51
    one_col = imports.read_rows(b"A1\nA2\nA3\n", name="s.csv")
    assert [r.serial for r in one_col] == ["A1", "A2", "A3"]
    with pytest.raises(ValidationError) as exc:
        imports.read_rows(b"A1\nA2,x\n", name="s.csv")  # not one column after all
    assert exc.value.code == "import_no_serial_column"


def test_a_sheet_beyond_the_limit_is_refused_before_openpyxl_opens_it(monkeypatch):
    # openpyxl reads the whole shared-strings table on opening: the 300 000-row sheet's 27 s.
    data = _xlsx(300)
    monkeypatch.setattr(imports, "MAX_ROWS", 100)

    def never(*args, **kwargs):
        raise AssertionError("openpyxl opened a sheet beyond the limit")

    monkeypatch.setattr(openpyxl, "load_workbook", never)
    with pytest.raises(ValidationError) as exc:
        imports.read_rows(data, name="big.xlsx")
    assert exc.value.code == "import_too_many"
    t0 = time.perf_counter()
    assert imports._xlsx_rows_beyond(data, 100) and not imports._xlsx_rows_beyond(data, 301)
    assert time.perf_counter() - t0 < 30  # generous: a loaded 2-core machine
