"""CSV/TSV reader, LogFormatError and preview().

Reference values come from the text written by each test (the numbers in the file are the
truth); conversions use the definition 1 rad = 180/π deg.
"""

import math
import pickle
from datetime import UTC, datetime

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.errors import AnalysisError, LogFormatError, RecordTooShortError
from analysis.readers import preview, read_log


def _write(tmp_path, name, text, encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def _raises_at(path, line, match=None, **kw):
    with pytest.raises(LogFormatError) as info:
        read_log(path, **kw)
    err = info.value
    assert err.line == line, str(err)
    assert err.path == str(path)
    assert str(err).startswith(f"{path.name}, line {line}: ")
    if match is not None:
        assert match in str(err), str(err)
    return err


# --- errors ---------------------------------------------------------------------------------


def test_log_format_error_formats_file_line_message_expected():
    err = LogFormatError("/tmp/x/bench.csv", 7, "'abc' is not a number", expected="a number")
    assert str(err) == "bench.csv, line 7: 'abc' is not a number (expected a number)"
    assert isinstance(err, AnalysisError) and isinstance(err, ValueError)
    assert (err.path, err.line, err.message, err.expected) == (
        "/tmp/x/bench.csv",
        7,
        "'abc' is not a number",
        "a number",
    )


def test_log_format_error_without_line_or_expected():
    assert str(LogFormatError("a/b.log", None, "empty file")) == "b.log: empty file"


def test_errors_survive_pickling():
    err = pickle.loads(pickle.dumps(LogFormatError("b.csv", 3, "bad", expected="good")))
    assert str(err) == "b.csv, line 3: bad (expected good)"
    short = pickle.loads(pickle.dumps(RecordTooShortError("short", duration_s=5.0, required_s=60)))
    assert (str(short), short.duration_s, short.required_s) == ("short", 5.0, 60)


# --- reading -------------------------------------------------------------------------------


def test_it_reads_one_csv_with_time_reference_and_device(tmp_path):
    path = _write(
        tmp_path, "run.csv", "time_s,x_deg,y_deg\n0.0,1.5,1.6\n0.1,2.5,2.4\n0.2,3.5,3.7\n"
    )
    rec = read_log(path)
    assert rec.fmt == "csv" and rec.delimiter == "," and rec.decimal == "."
    assert rec.roles == {"time_s": "time", "x_deg": "reference", "y_deg": "device"}
    np.testing.assert_array_equal(rec.channels["reference"].t, [0.0, 0.1, 0.2])
    np.testing.assert_array_equal(rec.channels["reference"].values, [1.5, 2.5, 3.5])
    np.testing.assert_array_equal(rec.channels["device"].values, [1.6, 2.4, 3.7])
    assert rec.channels["device"].unit == "deg" and rec.channels["device"].t0 is None
    assert rec.n_used == 3 and rec.rejected == ()


def test_it_reads_semicolon_decimal_comma_russian_export(tmp_path):
    # Russian Excel: ';' delimiter, ',' decimal, Windows-1251 comment line and header.
    text = "# стенд №2\nt;x;y;комментарий\n0,000;12,5;12,4;а\n0,125;-0,25;1e-3;б\n"
    path = _write(tmp_path, "run.csv", text, encoding="cp1251")
    rec = read_log(path)
    assert (rec.delimiter, rec.decimal, rec.encoding, rec.header_line) == (";", ",", "cp1251", 2)
    np.testing.assert_array_equal(rec.channels["reference"].t, [0.0, 0.125])
    np.testing.assert_array_equal(rec.channels["reference"].values, [12.5, -0.25])
    np.testing.assert_array_equal(rec.channels["device"].values, [12.4, 0.001])
    assert rec.roles["комментарий"] == "skipped"
    assert any("комментарий" in n for n in rec.notes)


def test_it_converts_radians_from_the_header_suffix(tmp_path):
    path = _write(tmp_path, "r.tsv", "t\tref_rad\tdut [mrad]\n0\t0.5\t100\n1\t-1\t-50\n")
    rec = read_log(path)
    assert rec.delimiter == "\t"
    assert rec.units == {"t": "s", "ref_rad": "rad", "dut [mrad]": "mrad"}
    np.testing.assert_allclose(
        rec.channels["reference"].values, np.array([0.5, -1]) * 180 / math.pi
    )
    np.testing.assert_allclose(
        rec.channels["device"].values, np.array([0.1, -0.05]) * 180 / math.pi
    )
    assert rec.channels["reference"].unit == "deg"


def test_it_applies_the_unit_option_to_columns_without_one(tmp_path):
    path = _write(tmp_path, "r.csv", "t,x,y_deg\n0,1,1\n1,2,2\n")
    rec = read_log(path, unit="rad")
    np.testing.assert_allclose(rec.channels["reference"].values, [180 / math.pi, 360 / math.pi])
    np.testing.assert_array_equal(rec.channels["device"].values, [1, 2])  # header unit wins


def test_it_assumes_degrees_and_says_so(tmp_path):
    rec = read_log(_write(tmp_path, "r.csv", "t,x\n0,1\n1,2\n"))
    assert rec.channels["reference"].unit == "deg"
    assert "column 'x' has no unit: degrees assumed" in rec.notes


def test_it_rejects_an_unknown_unit_in_the_header(tmp_path):
    _raises_at(_write(tmp_path, "r.csv", "t,x_grad,y\n0,1,1\n"), 1, "unknown unit 'grad'")
    _raises_at(_write(tmp_path, "s.csv", "t,x [gon],y\n0,1,1\n"), 1, "unknown unit 'gon'")


def test_it_rejects_an_unknown_unit_option(tmp_path):
    path = _write(tmp_path, "r.csv", "t,x,y\n0,1,1\n")
    with pytest.raises(LogFormatError, match=r"r\.csv: unknown unit 'gon' \(unit= option\)"):
        read_log(path, unit="gon")


def test_it_reads_iso_timestamps_as_t0_and_seconds(tmp_path):
    text = (
        "timestamp,reference,device\n"
        "2024-05-01T10:00:00.000Z,1,1\n"
        "2024-05-01T10:00:00.250Z,2,2\n"
        "2024-05-01T13:00:01.000+03:00,3,3\n"  # the same day 10:00:01 UTC
    )
    rec = read_log(_write(tmp_path, "iso.csv", text))
    ch = rec.channels["reference"]
    assert ch.t0 == datetime(2024, 5, 1, 10, 0, 0, tzinfo=UTC)
    np.testing.assert_allclose(ch.t, [0.0, 0.25, 1.0], atol=1e-9)
    assert rec.timebase == "iso8601"


def test_it_takes_explicit_column_names(tmp_path):
    text = "zeit_ms;stand;pruefling;x\n0;1,5;1,4;9\n500;2,5;2,6;9\n"
    rec = read_log(
        _write(tmp_path, "c.csv", text),
        time_col="zeit_ms",
        reference_col="stand",
        device_col="pruefling",
    )
    np.testing.assert_array_equal(rec.channels["reference"].t, [0.0, 0.5])  # ms → s
    np.testing.assert_array_equal(rec.channels["device"].values, [1.4, 2.6])
    assert rec.roles["x"] == "other" and rec.channels["x"].values.tolist() == [9, 9]


def test_it_reads_a_whitespace_table_without_time_given_fs(tmp_path):
    rec = read_log(_write(tmp_path, "w.txt", "Roll Pitch\n 1  -2\n 3 4\n5 6\n"), fs=2.0, unit="1")
    assert rec.delimiter is None and rec.timebase == "fs"
    np.testing.assert_array_equal(rec.channels["Roll"].t, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(rec.channels["Pitch"].values, [-2, 4, 6])
    assert rec.channels["Pitch"].unit == "1"


# --- bad input: each names the line ---------------------------------------------------------


def test_it_rejects_a_non_numeric_value_with_its_line(tmp_path):
    path = _write(tmp_path, "r.csv", "t,x,y\n0,1,1\n\n1,2,2\n2,abc,3\n")
    err = _raises_at(path, 5, "column 'x': 'abc' is not a number")
    assert err.expected == "a finite number with decimal '.'"


def test_it_rejects_an_empty_value(tmp_path):
    _raises_at(_write(tmp_path, "r.csv", "t;x;y\n0;1;1\n1;;2\n"), 3, "empty value")


def test_it_rejects_unsorted_time(tmp_path):
    path = _write(tmp_path, "r.csv", "t,x,y\n0,1,1\n1,1,1\n# note\n0.5,1,1\n")
    err = _raises_at(path, 5, "goes back from 1 s (line 3)")
    assert err.expected == "strictly increasing time"


def test_it_rejects_duplicated_time(tmp_path):
    _raises_at(
        _write(tmp_path, "r.csv", "t,x,y\n0,1,1\n1,1,1\n1,2,2\n"),
        4,
        "duplicated time 1 s (same as line 3)",
    )


def test_it_rejects_a_gap_longer_than_max_gap_s(tmp_path):
    path = _write(tmp_path, "r.csv", "t,x,y\n0,1,1\n0.1,1,1\n0.2,1,1\n5.2,1,1\n")
    err = _raises_at(path, 5, "gap of 5 s after line 4", max_gap_s=1.0)
    assert "max_gap_s = 1 s" in err.expected
    assert read_log(path).n_used == 4  # without the option the gap is accepted


def test_it_rejects_an_empty_file(tmp_path):
    with pytest.raises(LogFormatError, match=r"^e\.csv: empty file"):
        read_log(_write(tmp_path, "e.csv", "\n  \n"))


def test_it_rejects_a_header_without_data(tmp_path):
    _raises_at(_write(tmp_path, "h.csv", "t,x,y\n"), 2, "no data rows after the header")


def test_it_rejects_a_file_without_time_column(tmp_path):
    err = _raises_at(_write(tmp_path, "n.csv", "a,x,y\n0,1,1\n"), 1, "missing column: no time")
    assert "fs=" in err.expected


def test_it_rejects_a_missing_explicit_column(tmp_path):
    err = _raises_at(
        _write(tmp_path, "n.csv", "t,x,y\n0,1,1\n"),
        1,
        "no column named 'bench_angle'",
        reference_col="bench_angle",
    )
    assert err.expected == "one of 't', 'x', 'y'"


def test_it_rejects_a_row_with_the_wrong_number_of_fields(tmp_path):
    _raises_at(_write(tmp_path, "n.csv", "t;x;y\n0;1;1\n1;1\n"), 3, "2 fields")


def test_it_rejects_a_first_line_of_numbers(tmp_path):
    _raises_at(_write(tmp_path, "n.csv", "0,1,1\n1,1,1\n"), 1, "not column names")


def test_it_rejects_two_reference_columns(tmp_path):
    _raises_at(_write(tmp_path, "n.csv", "t,x,ref,y\n0,1,1,1\n"), 1, "2 reference columns")


def test_it_rejects_a_non_numeric_time(tmp_path):
    _raises_at(_write(tmp_path, "n.csv", "t,x\n0,1\n1,1\nnoon,1\n"), 4, "'noon' is not a number")
    _raises_at(
        _write(tmp_path, "m.csv", "time,x\n2024-01-01T00:00:00,1\nnoon,1\n"),
        3,
        "neither seconds nor an ISO-8601 timestamp",
    )


# --- property: CSV round trip ----------------------------------------------------------------


@st.composite
def _tables(draw):
    n = draw(st.integers(2, 40))
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=n, max_size=n))
    x = draw(st.lists(st.floats(-1e4, 1e4), min_size=n, max_size=n))
    y = draw(st.lists(st.floats(-1e4, 1e4), min_size=n, max_size=n))
    delimiter = draw(st.sampled_from([",", ";", "\t"]))
    decimal = "." if delimiter == "," else draw(st.sampled_from([".", ","]))
    digits = draw(st.integers(0, 6))
    return np.cumsum(steps), np.array(x), np.array(y), delimiter, decimal, digits


@settings(max_examples=60, deadline=None)
@given(_tables())
def test_random_tables_read_back_within_formatting_precision(tmp_path_factory, table):
    t, x, y, delimiter, decimal, digits = table
    tmp = tmp_path_factory.mktemp("rt")

    def fmt(v, d):
        return f"{v:.{d}f}".replace(".", decimal)

    # time is written with 6 decimals so that the rounded steps stay positive (step ≥ 1 ms)
    rows = [
        delimiter.join([fmt(a, 6), fmt(b, digits), fmt(c, digits)])
        for a, b, c in zip(t, x, y, strict=True)
    ]
    path = tmp / "rt.csv"
    path.write_text(delimiter.join(["t", "x", "y"]) + "\n" + "\n".join(rows) + "\n")
    rec = read_log(path)
    assert rec.delimiter == delimiter
    half_ulp = 0.5 * 10.0**-digits + 1e-9 * 1e4
    np.testing.assert_allclose(rec.channels["reference"].values, x, rtol=0, atol=half_ulp)
    np.testing.assert_allclose(rec.channels["device"].values, y, rtol=0, atol=half_ulp)
    np.testing.assert_allclose(rec.channels["device"].t, t, rtol=0, atol=0.5e-6 + 1e-12 * t.max())


# --- preview ---------------------------------------------------------------------------------


def test_preview_describes_a_csv_for_the_upload_page(tmp_path):
    rows = "\n".join(f"{k * 0.01:.2f};{k},5;{k},4".replace(".", ",") for k in range(30))
    path = _write(tmp_path, "p.csv", "t;x_deg;y_rad\n" + rows + "\n")
    info = preview(path, rows=3)
    assert info["format"] == "csv" and info["delimiter"] == "semicolon" and info["decimal"] == ","
    assert info["columns"] == [
        {"name": "t", "role": "time", "unit": "s"},
        {"name": "x_deg", "role": "reference", "unit": "deg"},
        {"name": "y_rad", "role": "device", "unit": "rad"},
    ]
    assert info["rows"] == [["0,00", "0,5", "0,4"], ["0,01", "1,5", "1,4"], ["0,02", "2,5", "2,4"]]
    assert info["fs_hz"] == pytest.approx(100.0)  # steps of 0.01 s written in the file
    assert info["error"] is None
    import json

    json.dumps(info)  # JSON-safe


def test_preview_reports_the_error_instead_of_raising(tmp_path):
    info = preview(_write(tmp_path, "p.csv", "t,x,y\n0,1,1\n1,zz,1\n"))
    assert info["error"]["line"] == 3 and "'zz' is not a number" in info["error"]["message"]
    assert [c["name"] for c in info["columns"]] == ["t", "x", "y"]


def _xor(body):
    c = 0
    for ch in body:
        c ^= ord(ch)
    return f"{c:02X}"


def test_preview_counts_nmea_sentences(tmp_path):
    bodies = ["HEHDT,10.0,T", "HEHDT,10.5,T", "PSXN,23,0.5,-1.0,10.2,0.1", "HEHDT,11.0,T"]
    lines = [f"2024-01-01T00:00:0{k}.5Z ${b}*{_xor(b)}" for k, b in enumerate(bodies)]
    lines.insert(1, "# a comment")
    info = preview(_write(tmp_path, "p.log", "\n".join(lines) + "\n"), rows=2)
    assert info["format"] == "nmea" and info["timebase"] == "iso8601"
    assert info["sentence_counts"] == {"HEHDT": 3, "PSXN,23": 1}
    assert info["rows"] == lines[:2]
    assert info["n_rejected"] == 1 and info["rejected_first"][0]["line"] == 2
    assert info["channels"]["heading"]["n"] == 3 and info["channels"]["heading"]["source"] == "HDT"
    assert info["fs_hz"] == pytest.approx(2 / 3.0)  # 3 HDT over 3 s of logger time


# --- the fast (pandas C tokeniser) path equals the line-by-line path ---------------------------


def _by_path(path, fast, **opts):
    """The record (or the error text) of one reader path; the line-by-line path is the truth."""
    from analysis.readers import _read, _sniff
    from analysis.readers._text import load

    src = load(path)
    fmt = opts.pop("fmt", None) or _sniff(src)
    try:
        return _read(src, fmt, opts, fast=fast)
    except LogFormatError as exc:
        return str(exc)


def assert_same_record(a, b):
    """Two LogRecords equal field by field, channel arrays bit for bit (or equal errors)."""
    from dataclasses import fields

    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    for f in fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if f.name != "channels":
            assert va == vb, f.name
            continue
        assert list(va) == list(vb)
        for name, ca in va.items():
            cb = vb[name]
            assert (ca.name, ca.unit, ca.t0, ca.source) == (cb.name, cb.unit, cb.t0, cb.source)
            for attr in ("t", "values", "lines"):
                np.testing.assert_array_equal(getattr(ca, attr), getattr(cb, attr))


CSV_VARIANTS = {
    "comma": "t,x,y\n0,1.5,1.25\n0.001,-2,3e-3\n0.002,4,5\n",
    "comments-and-blank-lines": "# bench 2\n\nt,x,y\n0,1,2\n# pause\n\n   \n0.5,3,4\n"
    "  # indented comment\n1.0,5,6\n",
    "crlf-and-bom": "\ufefft;x;y\r\n0;1,5;2\r\n1;3,5;4\r\n",
    "excel-trailing-delimiters": "t;x;y;\n0;1,5;2;\n1;3,5;4;\n2;5;6;\n",
    "trailing-delimiters-rows-only": "t,x,y\n0,1,2,\n1,3,4,,\n",
    "tab-units": "t_ms\tref_rad\tdut [mrad]\n0\t0.5\t100\n250\t-1\t-50\n",
    "whitespace": "time  x   y\n 0.0  1.0  2.0\n0.1\t3.0 4.0\n",
    "iso-time": "timestamp,x,y\n2024-05-01T10:00:00.000Z,1,2\n2024-05-01T10:00:00.125Z,3,4\n",
    "text-column": "t,x,y,note\n0,1,2,ok\n1,3,4,\n2,5,6,late\n",
    "empty-other-column": "t,x,y,temp\n0,1,2,20.5\n1,3,4,\n",
    "quoted-header": '"t","x","y"\n0,1,2\n1,3,4\n',
    "quoted-fields": 't,x,y\n0,"1",2\n1,3,"4"\n',
    "reference-only": "t,x\n0,1\n1,2\n",
}


@pytest.mark.parametrize("name", sorted(CSV_VARIANTS))
def test_fast_csv_path_gives_the_record_of_the_line_by_line_path(tmp_path, name):
    # truth: the line-by-line csv-module reader of the same bytes (a second method)
    path = _write(tmp_path, f"{name}.csv", CSV_VARIANTS[name])
    fast, slow = _by_path(path, True), _by_path(path, False)
    assert not isinstance(slow, str), slow
    assert_same_record(fast, slow)


def test_decimal_comma_is_sniffed_past_the_fast_paths_head(tmp_path):
    # 1 500 comment lines before the data: the head holds no data row, so the fast path
    # defers; the decimal comma (truth: written here) is still found in the first 200 rows.
    body = "".join(f"{k / 10:.1f};{k},5;{k},25\n".replace(".", ",") for k in range(300))
    path = _write(tmp_path, "late.csv", "# c\n" * 1500 + "t;x;y\n" + body)
    rec = read_log(path)
    assert rec.decimal == "," and rec.header_line == 1501
    np.testing.assert_array_equal(rec.channels["reference"].values[:2], [0.5, 1.5])
    assert rec.channels["reference"].lines[0] == 1502


BAD_CSV = {
    # name: (text, line, message part) — the line is counted by hand in the text
    "letters-after-comments": ("# a\nt,x,y\n\n0,1,2\n# b\n1,abc,4\n", 6, "'abc' is not a number"),
    "empty-value": ("t,x,y\n0,1,2\n1,,4\n", 3, "empty value is not a number"),
    "too-few-fields": ("t,x,y\n0,1,2\n\n1,4\n", 4, "2 fields"),
    "too-many-fields": ("t,x,y\n0,1,2\n1,4,5,6\n", 3, "4 fields"),
    "time-back": ("t,x,y\n0,1,2\n# c\n2,1,2\n1,1,2\n", 5, "goes back from 2 s (line 4)"),
    "duplicated-time": ("t,x,y\n0,1,2\n0,1,2\n", 3, "duplicated time 0 s (same as line 2)"),
    "nan": ("t,x,y\n0,1,2\n1,nan,2\n", 3, "'nan' is not a number"),
    "infinity": ("t,x,y\n0,1,2\n1,2,inf\n", 3, "'inf' is not a number"),
    "bad-time": ("t,x,y\n0,1,2\nx,1,2\n", 3, "time column 't': 'x' is not a number"),
    "unquoted-quote": ('t,x,y\n0,1,2\n1,"2,3\n2,4,5\n', 3, "fields"),
}


@pytest.mark.parametrize("name", sorted(BAD_CSV))
def test_bad_csv_names_the_same_line_on_both_paths(tmp_path, name):
    text, line, part = BAD_CSV[name]
    path = _write(tmp_path, f"{name}.csv", text)
    err = _raises_at(path, line, part)
    assert _by_path(path, False) == str(err)


def test_a_bad_value_deep_in_a_long_file_names_its_line(tmp_path):
    rows = [f"{k / 1000:.3f},{k % 7},{k % 5}" for k in range(20_000)]
    rows[12_344] = "12.344,1.2.3,4"  # data row 12 345 → line 12 346 after the header
    path = _write(tmp_path, "long.csv", "t,x,y\n" + "\n".join(rows) + "\n")
    _raises_at(path, 12_346, "'1.2.3' is not a number")


def test_channels_carry_the_file_line_of_each_sample(tmp_path):
    path = _write(tmp_path, "l.csv", "# head\nt,x,y\n0,1,2\n\n# c\n1,3,4\n2,5,6\n")
    rec = read_log(path, max_gap_s=5)
    # lines counted by hand: data on 3, 6, 7
    for ch in rec.channels.values():
        np.testing.assert_array_equal(ch.lines, [3, 6, 7])
        assert ch.lines.dtype == np.int64


def test_gap_refusal_is_kept_and_names_the_line(tmp_path):
    path = _write(tmp_path, "g.csv", "t,x,y\n0,1,2\n1,1,2\n\n5,1,2\n")
    _raises_at(path, 5, "gap of 4 s after line 3", max_gap_s=2.0)


# --- files that are not text logs ---------------------------------------------------------


def test_a_million_character_line_is_a_log_format_error_with_its_line(tmp_path):
    path = _write(tmp_path, "wide.csv", "t,x,y\n0,1,2\n1," + "9" * 1_000_000 + ",2\n")
    _raises_at(path, 3, "a line of 1000004 characters")
    out = preview(path)
    assert out["error"]["line"] == 3


def test_a_field_longer_than_the_csv_module_limit_is_a_log_format_error(tmp_path):
    # 200 000 characters inside quotes: csv.Error (field larger than the csv module's
    # limit of 131 072) escaped as a 500 before; now the line is refused by its length
    path = _write(tmp_path, "q.csv", 't,x,y\n0,1,2\n1,"' + "9" * 200_000 + '",2\n')
    _raises_at(path, 3, "a line of 200006 characters")


def test_csv_module_errors_are_log_format_errors_with_the_line():
    from analysis.readers.csvlog import _split_row

    with pytest.raises(LogFormatError) as info:
        _split_row("f.csv", 7, '1,"' + "9" * 200_000 + '",2', ",")
    assert info.value.line == 7 and "cannot be split into fields" in info.value.message


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-le", "utf-16-be"])
def test_utf16_logs_are_read_with_and_without_bom(tmp_path, codec):
    text = "t;x;y\n0;1,5;2\n1;-3,25;4\n"
    path = _write(tmp_path, f"{codec}.csv", text, encoding=codec)
    rec = read_log(path)
    assert rec.encoding in ("utf-16-le", "utf-16-be")
    np.testing.assert_array_equal(rec.channels["reference"].values, [1.5, -3.25])
    np.testing.assert_array_equal(rec.channels["device"].lines, [2, 3])


MAGIC = {
    "gz": (b"\x1f\x8b\x08\x00" + bytes(20), "a gzip-compressed file: decompress it"),
    "zip": (b"PK\x03\x04" + bytes(26), "a zip archive: extract the log"),
    "bz2": (b"BZh91AY&SY" + bytes(20), "a bzip2-compressed file: decompress it"),
    "xz": (b"\xfd7zXZ\x00" + bytes(20), "an xz-compressed file"),
    "jpg": (
        b"\xff\xd8\xff\xe0\x00\x10JFIF\x00" + bytes(40),
        "not a text log (looks like JPEG image)",
    ),
    "png": (b"\x89PNG\r\n\x1a\n" + bytes(30), "not a text log (looks like PNG image)"),
    "pdf": (b"%PDF-1.7\n%\xe2\xe3\xcf\xd3\n1 0 obj\n", "not a text log (looks like PDF document)"),
    "nul": (b"t,x,y\n0,1,2\n1,\x00\x00,2\n", "not a text log (NUL byte at byte 14"),
}


@pytest.mark.parametrize("kind", sorted(MAGIC))
def test_compressed_and_binary_files_are_refused_by_name(tmp_path, kind):
    data, part = MAGIC[kind]
    path = tmp_path / f"upload.{kind}"
    path.write_bytes(data)
    with pytest.raises(LogFormatError) as info:
        read_log(path)
    assert part in str(info.value)
    assert info.value.line is not None
    assert preview(path)["error"]["message"] == info.value.message
    from analysis.readers import sniff_format

    with pytest.raises(LogFormatError):
        sniff_format(path)


def test_the_nul_byte_error_names_its_line(tmp_path):
    path = tmp_path / "n.csv"
    path.write_bytes(b"t,x,y\n0,1,2\n1,\x00\x00,2\n")
    _raises_at(path, 3, "NUL byte")


def test_control_bytes_of_a_binary_without_magic_are_refused(tmp_path):
    rng = np.random.default_rng(1)
    data = bytes(rng.integers(1, 32, 4000, dtype=np.uint8))
    path = tmp_path / "blob.bin"
    path.write_bytes(b"x" + data)
    with pytest.raises(LogFormatError, match="not a text log"):
        read_log(path)


# --- saving parsed channels -------------------------------------------------------------------


def test_npz_round_trip_gives_back_the_record(tmp_path):
    from analysis.readers import read_npz

    path = _write(
        tmp_path, "r.csv", "timestamp,x,y\n2024-05-01T10:00:00Z,1,2\n2024-05-01T10:00:00.5Z,3,4\n"
    )
    rec = read_log(path)
    back = read_npz(rec.to_npz(tmp_path / "r.npz"))
    # truth: the record itself, field by field and bit for bit
    assert_same_record(back, rec)
    assert back.summary() == rec.summary()


def test_npz_of_something_else_is_a_log_format_error(tmp_path):
    from analysis.readers import read_npz

    path = tmp_path / "x.npz"
    np.savez(path, a=np.arange(3))
    with pytest.raises(LogFormatError, match="not a saved log record"):
        read_npz(path)


FAST_VARIANTS = [
    "comma",
    "comments-and-blank-lines",
    "crlf-and-bom",
    "excel-trailing-delimiters",
    "trailing-delimiters-rows-only",
    "tab-units",
    "whitespace",
    "iso-time",
    "text-column",
    "quoted-header",
    "reference-only",
]


@pytest.mark.parametrize("name", FAST_VARIANTS)
def test_common_csv_layouts_take_the_fast_path(tmp_path, monkeypatch, name):
    from analysis.readers import csvlog

    calls = []
    real = csvlog._csv_layout

    def spy(*args, **kw):
        calls.append(kw.get("head", False))
        return real(*args, **kw)

    monkeypatch.setattr(csvlog, "_csv_layout", spy)
    read_log(_write(tmp_path, f"{name}.csv", CSV_VARIANTS[name]))
    assert calls == [True]  # only the head was split in Python


# --- profile tables and buoy spectra (analysis.readers.tables) --------------------------------


def test_profile_table_rows_and_their_lines(tmp_path):
    from analysis.readers.tables import read_profile_table

    path = _write(tmp_path, "p.csv", "# profile\nf_hz;G\n0,1;2\n\n0,2;3.5\n".replace("0,", "0."))
    f, G, lines = read_profile_table(path)
    # truth: the numbers and line numbers written above
    np.testing.assert_array_equal(f, [0.1, 0.2])
    np.testing.assert_array_equal(G, [2.0, 3.5])
    np.testing.assert_array_equal(lines, [3, 5])


def test_a_compressed_profile_table_is_refused_by_name(tmp_path):
    import gzip

    from analysis.profiles import read_profile_csv

    path = tmp_path / "p.csv.gz"
    path.write_bytes(gzip.compress(b"f,G\n0.1,2\n0.2,3\n"))
    with pytest.raises(LogFormatError, match="a gzip-compressed file: decompress it"):
        read_profile_csv(path, axis="roll")


def test_buoy_formats_are_one_table():
    from analysis.readers.tables import BUOY_FORMATS

    assert [b.name for b in BUOY_FORMATS] == ["spotter", "triaxys", "datawell"]


# --- lazy imports ----------------------------------------------------------------------------


def _modules_after(code: str) -> set[str]:
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
        cwd=root,
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_cli_help_imports_neither_numpy_nor_the_readers():
    mods = _modules_after(
        "import contextlib, io\nfrom analysis.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass"
    )
    assert "numpy" not in mods and "analysis.readers" not in mods and "pandas" not in mods


def test_reading_an_nmea_log_of_common_sentences_imports_neither_pandas_nor_pynmea2(tmp_path):
    path = tmp_path / "h.log"
    path.write_text(
        "".join(f"2024-03-01T10:00:{k:02d}.000Z $HEHDT,{k}.5,T*{_hdt(k)}\n" for k in range(20))
    )
    mods = _modules_after(f"from analysis.readers import read_log; read_log({str(path)!r})")
    assert "pandas" not in mods and "pynmea2" not in mods


def _hdt(k):
    c = 0
    for ch in f"HEHDT,{k}.5,T":
        c ^= ord(ch)
    return f"{c:02X}"


CSV_OPTION_CASES = [
    ("x,y\n1,2\n3,4\n", {"fs": 10.0}),
    (
        "stamp;a;b;c\n0;1,5;2;9\n1;3;4;9\n",
        {"time_col": "stamp", "reference_col": "a", "device_col": "c"},
    ),
    ("t,x,y\n0,1,2\n1,3,4\n", {"unit": "rad"}),
    ("t,x,y\n0,1,2\n1,3,4\n", {"delimiter": ";"}),
    ("t x y\n0 1,5 2\n1 3 4\n", {"delimiter": " ", "decimal": ","}),
]


@pytest.mark.parametrize(("text", "opts"), CSV_OPTION_CASES)
def test_fast_csv_path_with_options_gives_the_line_by_line_record(tmp_path, text, opts):
    # truth: the line-by-line reader with the same options
    path = _write(tmp_path, "o.csv", text)
    assert_same_record(_by_path(path, True, **opts), _by_path(path, False, **opts))


def test_a_header_after_a_thousand_comment_lines_is_found(tmp_path):
    path = _write(tmp_path, "c.csv", "# c\n" * 1200 + "t,x,y\n" + "# d\n" * 1200 + "0,1,2\n1,3,4\n")
    rec = read_log(path)
    assert rec.header_line == 1201
    np.testing.assert_array_equal(rec.channels["device"].lines, [2402, 2403])
    out = preview(path)
    assert out["error"] is None and out["rows"] == [["0", "1", "2"], ["1", "3", "4"]]


def test_cli_evaluate_of_a_csv_imports_no_scipy(tmp_path):
    # the Blackman–Tukey path runs on numpy.fft (bitwise pocketfft) and analysis._numeric
    t = np.arange(4000) / 100.0
    x = 3.0 * np.sin(2 * np.pi * 0.2 * t)
    path = tmp_path / "pair.csv"
    path.write_text(
        "t,x,y\n"
        + "".join(
            f"{a:.2f},{b:.6f},{b + 0.01 * np.sin(a):.6f}\n" for a, b in zip(t, x, strict=True)
        )
    )
    mods = _modules_after(
        "import contextlib, io\nfrom analysis.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n    main(['evaluate', {str(path)!r}])"
    )
    assert "analysis.spectral" in mods
    assert not {m for m in mods if m == "scipy" or m.startswith("scipy.")}


def test_unit_csv_only_converts_a_csv_and_leaves_an_nmea_log_in_degrees(tmp_path):
    # truth: rad → deg is ×180/π; an NMEA log sends degrees and would refuse unit="rad"
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text("t,x,y\n0,0.5,0.25\n1,1.0,0.75\n")
    rec = read_log(csv_path, unit="rad", unit_csv_only=True)
    np.testing.assert_allclose(rec.channels["reference"].values, np.degrees([0.5, 1.0]))
    nmea_path = tmp_path / "h.log"
    nmea_path.write_text(
        "".join(f"2024-03-01T10:00:{k:02d}.000Z $HEHDT,{k}.5,T*{_hdt(k)}\n" for k in range(20))
    )
    with pytest.raises(LogFormatError, match="NMEA 0183 sends degrees"):
        read_log(nmea_path, unit="rad")
    rec = read_log(nmea_path, unit="rad", unit_csv_only=True)
    np.testing.assert_allclose(rec.channels["heading"].values, np.arange(20) + 0.5)
