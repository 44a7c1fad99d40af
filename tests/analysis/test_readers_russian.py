"""CSV logs with Russian column names (a Russian Excel export): time, reference, device.

The truth is the table written by the test itself: the values and times put in the file,
converted by the unit named in its header (degrees, radians, seconds, milliseconds).
"""

import math

import numpy as np
import pytest

from analysis.errors import LogFormatError
from analysis.readers import preview, read_log

from .test_readers import _by_path, assert_same_record

N = 300  # rows: more than the fast path's decimal-sniffing head needs
T = np.arange(N) * 0.125  # s
X = np.round(np.sin(np.arange(N) / 7.0) * 10, 3)  # reference, in the header's unit
Y = np.round(X + 0.05 * np.cos(np.arange(N) / 3.0), 3)  # device


def _russian_export(tmp_path, header, *, t=T, encoding="cp1251", name="run.csv"):
    """Semicolon-separated, decimal comma, Windows-1251: as Russian Excel saves a CSV."""
    rows = [f"{a:.3f};{b:.3f};{c:.3f}".replace(".", ",") for a, b, c in zip(t, X, Y, strict=True)]
    path = tmp_path / name
    path.write_bytes((header + "\n" + "\n".join(rows) + "\n").encode(encoding))
    return path


@pytest.mark.parametrize(
    "header",
    [
        "время_с;эталон_град;прибор_град",  # the export named in issue 17
        "ВРЕМЯ_С;ЭТАЛОН_ГРАД;ПРИБОР_ГРАД",
        "Время, с;Эталон, град;Прибор, град",
        "Время (с);эталон (град);датчик [град]",
        "время;опорный;устройство",
        "Время, сек;Эталонный, °;Изделие, градусы",
        "время_с;стенд_град;испытуемый_град",
    ],
)
def test_russian_headers_name_time_reference_and_device(tmp_path, header):
    path = _russian_export(tmp_path, header)
    rec = read_log(path)
    names = header.split(";")
    assert rec.roles == dict(zip(names, ["time", "reference", "device"], strict=True))
    assert (rec.delimiter, rec.decimal, rec.encoding) == (";", ",", "cp1251")
    np.testing.assert_allclose(rec.channels["reference"].t, T, atol=5e-4)
    np.testing.assert_allclose(rec.channels["reference"].values, X, atol=5e-4)
    np.testing.assert_allclose(rec.channels["device"].values, Y, atol=5e-4)
    assert rec.channels["device"].unit == "deg"
    # the fast path and the line-by-line path (second method) give the same record
    assert_same_record(_by_path(path, True), _by_path(path, False))


def test_russian_units_convert_radians_and_milliseconds(tmp_path):
    t_ms = T * 1000.0
    path = _russian_export(tmp_path, "Время, мс;Эталон (рад);прибор_мрад", t=t_ms)
    rec = read_log(path)
    assert rec.units == {"Время, мс": "ms", "Эталон (рад)": "rad", "прибор_мрад": "mrad"}
    np.testing.assert_allclose(rec.channels["reference"].t, T, atol=1e-9)
    np.testing.assert_allclose(rec.channels["reference"].values, X * 180 / math.pi, rtol=1e-12)
    np.testing.assert_allclose(rec.channels["device"].values, Y * 0.18 / math.pi, rtol=1e-12)


def test_a_utf8_export_with_bom_and_yo_is_read_too(tmp_path):
    # "Ё" is written "Е" by some and "Ё" by others; UTF-8 with BOM is LibreOffice's export
    path = _russian_export(tmp_path, "\ufeffВремя, с;эталон_град;измерЁнный_град", encoding="utf-8")
    rec = read_log(path)
    assert list(rec.roles.values()) == ["time", "reference", "device"]


def test_preview_lists_russian_columns_with_their_roles_and_units(tmp_path):
    info = preview(_russian_export(tmp_path, "время_с;эталон_град;прибор_град"), rows=2)
    assert info["error"] is None
    assert info["columns"] == [
        {"name": "время_с", "role": "time", "unit": "s"},
        {"name": "эталон_град", "role": "reference", "unit": "deg"},
        {"name": "прибор_град", "role": "device", "unit": "deg"},
    ]


def test_an_unknown_russian_unit_on_a_role_column_is_named(tmp_path):
    path = _russian_export(tmp_path, "время_с;эталон (попугаи);прибор_град")
    with pytest.raises(LogFormatError, match="unknown unit 'попугаи'") as info:
        read_log(path)
    assert info.value.line == 1 and "град" in info.value.expected


def test_a_russian_time_unit_on_a_value_column_is_refused(tmp_path):
    path = _russian_export(tmp_path, "время_с;эталон_с;прибор_град")
    with pytest.raises(LogFormatError, match="has the time unit 's'"):
        read_log(path)


def test_an_unrelated_russian_header_still_has_no_time_column(tmp_path):
    path = _russian_export(tmp_path, "номер;эталон_град;прибор_град")
    with pytest.raises(LogFormatError) as info:
        read_log(path)
    assert info.value.code == "no_time_column"
    assert info.value.params["columns"] == ["номер", "эталон_град", "прибор_град"]
