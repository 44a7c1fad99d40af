"""NMEA 0183 decoding (analysis.nmea) and the NMEA path of read_log.

Truth: the fields written in each sentence; checksums from a plain XOR loop written here
(NMEA 0183 v4.11: XOR of the characters between '$' and '*'), and the checksums the real
devices wrote; the day-of-year date 2019 day 085 = 26 March (openrvdas-lmg1903/SOURCE.md).
"""

from datetime import UTC, datetime

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.errors import LogFormatError
from analysis.nmea import (
    decode_sentence,
    nmea_checksum,
    parse_logger_prefix,
    parse_number,
    split_sentence,
)
from analysis.readers import read_log


def _xor(body: str) -> str:
    c = 0
    for ch in body:
        c ^= ord(ch)
    return f"{c:02X}"


def _s(body: str, stamp: str | None = None) -> str:
    line = f"${body}*{_xor(body)}"
    return f"{stamp} {line}" if stamp else line


def _decode(text: str):
    return decode_sentence(split_sentence(text))


def _write(tmp_path, lines, name="dev.log"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _iso(seconds: float) -> str:
    whole = int(seconds)
    return f"2024-03-01T10:{whole // 60:02d}:{whole % 60:02d}.{round((seconds - whole) * 1e6):06d}Z"


# --- checksums -------------------------------------------------------------------------------


def test_checksums_of_real_sentences_match_what_the_device_wrote():
    # from NBP1406_gyr1 (lower-case hex) and LMG1903_lsep
    assert split_sentence("$HEHDT,218.53,T*12").checksum_ok is True
    assert split_sentence("$HEHDT,218.19,T*1c").checksum_ok is True  # lower-case hex
    assert nmea_checksum("PSXN,23,-0.36,0.73,134.16,-0.02") == "3A"
    assert split_sentence("$HEHDT,218.53,T*13").checksum_ok is False
    assert split_sentence("$HEHDT,218.53,T*1G").checksum_ok is False
    missing = split_sentence("$GPZDA,000000,01,08,2014,7")
    assert missing.checksum is None and missing.checksum_ok is None


_BODY = st.text(
    alphabet=st.characters(min_codepoint=32, max_codepoint=126, exclude_characters="$!*,"),
    min_size=1,
    max_size=60,
)


@settings(max_examples=200, deadline=None)
@given(
    st.from_regex(r"[A-Z]{2}[A-Z]{3}", fullmatch=True), st.lists(_BODY, max_size=8), st.booleans()
)
def test_random_sentences_verify_with_either_hex_case(address, fields, lower):
    body = ",".join([address, *fields])
    cs = _xor(body)
    sentence = split_sentence(f"${body}*{cs.lower() if lower else cs}")
    assert sentence.checksum_ok is True and nmea_checksum(body) == cs
    assert sentence.fields == tuple(fields) and sentence.address == address


@settings(max_examples=200, deadline=None)
@given(st.lists(_BODY, min_size=1, max_size=6), st.data())
def test_a_changed_character_breaks_the_checksum(fields, data):
    body = ",".join(["GPHDT", *fields])
    i = data.draw(st.integers(6, len(body) - 1)) if len(body) > 6 else None
    if i is None:
        return
    new = chr((ord(body[i]) - 32 + 1) % 95 + 32)
    changed = body[:i] + new + body[i + 1 :]
    if "$" in changed or "*" in changed or "!" in changed:
        return
    assert split_sentence(f"${changed}*{_xor(body)}").checksum_ok is False


# --- fields ----------------------------------------------------------------------------------


def test_parse_number_refuses_malformed_numbers():
    assert parse_number("+00.39") == 0.39 and parse_number("-0003.0") == -3.0
    for bad in ("-1.-3", "1,5", "nan", "inf", "", "1.2.3", "--1"):
        with pytest.raises(ValueError):
            parse_number(bad)


@pytest.mark.parametrize(
    ("text", "kind", "values"),
    [
        ("$HEHDT,218.53,T", "HDT", {"heading": 218.53}),
        ("$24HDG,182.1,00.0,E,00.0,E", "HDG", {"heading": 182.1}),  # numeric talker ID
        ("$APHDM,218.634,M", "HDM", {"heading": 218.634}),
        ("$GNTHS,244.28,A", "THS", {"heading": 244.28}),
        ("$TIROT,-0003.0,A", "ROT", {"rot": -3.0}),
        (
            "$PSXN,23,0.35,-1.74,218.26,0.58",
            "PSXN,23",
            {"roll": 0.35, "pitch": -1.74, "heading": 218.26, "heave": 0.58},
        ),
        (
            "$PASHR,204132.000,010.51,T,+00.39,-00.79,-00.84,0.151,0.075,0.555,1,0",
            "PASHR",
            {"heading": 10.51, "roll": 0.39, "pitch": -0.79, "heave": -0.84},
        ),
        (
            "$PASHR,ATT,12345.6,271.5,-1.25,2.5,0.01,0.02,0",
            "PASHR",
            {"heading": 271.5, "pitch": -1.25, "roll": 2.5},
        ),
        (
            "$IIXDR,C,,C,AIRTEMP,A,-1.0,D,HEEL,A,2.9,D,TRIM,P,,B,BARO,A,-3.9,D,RUDDER",
            "XDR",
            {"roll": -1.0, "pitch": 2.9},
        ),
        ("$APXDR,A,0.135,D,PTCH", "XDR", {"pitch": 0.135}),
        (
            "$PTNTHTM,142.2,N,1.7,N,-4.3,N,13.6,2454",
            "PTNTHTM",
            {"heading": 142.2, "pitch": 1.7, "roll": -4.3},
        ),
        (
            "$PSTI,036,003832.000,290322,244.28,2.77,0.00,R",
            "PSTI,036",
            {"heading": 244.28, "pitch": 2.77, "roll": 0.0},
        ),
        ("$GPVTG,220.6,T,,M,009.7,N,018.0,K", "VTG", {"course": 220.6}),
    ],
)
def test_it_decodes_heading_and_attitude_sentences(text, kind, values):
    dec = _decode(text)
    assert dec.kind == kind and dec.values == values and dec.problems == {}


def test_a_malformed_xdr_number_is_a_problem_not_a_crash():
    # signalk-nmea-samples/gofree-merrimac.log
    dec = _decode(
        "$IIXDR,C,C,10.7,C,AIRTEMP,A,0.5,D,HEEL,A,-1.-3,D,TRIM,P,1.026,B,BARO,A,A,-4.-3,D,RUDDER*18"
    )
    assert dec.values == {"roll": 0.5}
    assert dec.problems == {"pitch": "XDR TRIM field: '-1.-3' is not a number"}


@pytest.mark.parametrize(
    ("text", "quantity", "reason"),
    [
        ("$GPHDT,,T", "heading", "heading field: empty field"),
        ("$GNTHS,244.28,V", "heading", "mode 'V' (data not valid)"),
        ("$HEROT,0.5,V", "rot", "status 'V' (data not valid)"),
        (
            "$PTNTHTM,14223,N,169,N,-43,N,13641,2454",
            "heading",
            "heading 14223 outside [0, 360] deg",
        ),
        ("$PTNTHTM,14223,N,169,N,-43,N,13641,2454", "pitch", "pitch 169 outside [-90, 90] deg"),
        ("$PTNTHTM,142.2,C,1,N,-4,N,1,2", "heading", "heading status 'C' (not normal)"),
        ("$HCXDR,A,5,R,ROLL", "roll", "XDR group ROLL: type 'A' unit 'R', not angular in degrees"),
    ],
)
def test_unusable_fields_carry_a_reason(text, quantity, reason):
    assert _decode(text).problems[quantity] == reason


def test_rmc_and_zda_give_time_fixes():
    rmc = _decode("$GPRMC,204132.50,A,4205.73,N,08802.04,W,9.4,21.4,190214,,,D")
    assert rmc.fix == datetime(2014, 2, 19, 20, 41, 32, 500000, tzinfo=UTC)
    assert rmc.values == {"course": 21.4}
    zda = _decode("$GPZDA,195719,16,04,14,-02,00")  # two-digit year (gofree-merrimac)
    assert zda.fix == datetime(2014, 4, 16, 19, 57, 19, tzinfo=UTC)
    assert _decode("$GPGGA,195719,5310.8115,N,00525.7025,E,1,00,1.10,-2,M,,M,,") is None


def test_logger_prefixes_iso_four_decimals_and_day_of_year():
    stamp, rest, style = parse_logger_prefix("2014-08-01T00:00:00.183000Z $HEHDT,218.53,T*12")
    assert (stamp, rest, style) == (
        datetime(2014, 8, 1, 0, 0, 0, 183000, tzinfo=UTC),
        "$HEHDT,218.53,T*12",
        "iso8601",
    )
    stamp, _, _ = parse_logger_prefix("2018-12-06T00:00:00.0117Z $HEHDT,092.34,T*13")
    assert stamp == datetime(2018, 12, 6, 0, 0, 0, 11700, tzinfo=UTC)
    stamp, rest, style = parse_logger_prefix("19+085:10:05:54.447 $HEHDT,133.5,T*2B")
    assert stamp == datetime(2019, 3, 26, 10, 5, 54, 447000, tzinfo=UTC) and style == "doy"
    assert parse_logger_prefix("$HEHDT,133.5,T*2B") == (None, "$HEHDT,133.5,T*2B", None)


# --- read_log on NMEA ------------------------------------------------------------------------


def test_it_reads_a_prefixed_log_and_returns_every_channel(tmp_path):
    lines = [
        _s("HEHDT,10.0,T", _iso(0.0)),
        _s("PSXN,23,1.5,-0.5,10.1,0.2", _iso(0.1)),
        _s("HEHDT,10.5,T", _iso(1.0)),
        _s("PSXN,23,1.0,-0.2,10.6,0.1", _iso(1.1)),
    ]
    rec = read_log(_write(tmp_path, lines))
    assert set(rec.channels) == {"heading", "roll", "pitch", "heave"}
    assert rec.sources["heading"] == "HDT"  # HDT is preferred to PSXN,23 for heading
    np.testing.assert_allclose(rec.channels["heading"].t, [0.0, 1.0])
    assert rec.channels["heading"].t0 == datetime(2024, 3, 1, 10, 0, tzinfo=UTC)
    assert rec.channels["roll"].t0 == datetime(2024, 3, 1, 10, 0, 0, 100000, tzinfo=UTC)
    np.testing.assert_array_equal(rec.channels["pitch"].values, [-0.5, -0.2])
    only = read_log(_write(tmp_path, lines, "b.log"), quantity="heading", sentence="PSXN,23")
    assert set(only.channels) == {"heading"} and only.channels["heading"].values.tolist() == [
        10.1,
        10.6,
    ]


def test_non_nmea_lines_are_skipped_with_a_reason(tmp_path):
    lines = [
        "# device: test",
        '{"class":"VERSION","release":"3.23"}',
        "!AIVDM,1,1,,B,13aGhtw0R<OJf=6LgQ?Ad1FF05`L,0*24",
        "garbage",
        _s("GPRMC,120000,A,,,,,0.0,5.0,010124,,"),
        _s("HEHDT,1.0,T"),
        _s("GPRMC,120001,A,,,,,0.0,5.0,010124,,"),
        _s("HEHDT,2.0,T"),
    ]
    rec = read_log(_write(tmp_path, lines), quantity="heading")
    assert [(r.line, r.kind) for r in rec.rejected] == [
        (1, "comment"),
        (2, "json"),
        (3, "ais"),
        (4, "not-nmea"),
    ]
    assert "AIS" in rec.rejected[2].reason and "JSON" in rec.rejected[1].reason
    assert rec.channels["heading"].values.tolist() == [1.0, 2.0]


def test_rmc_zda_time_spreads_samples_evenly_between_fixes(tmp_path):
    # documented rule: j-th of n samples between fixes T_k, T_k+1 → T_k + j (T_k+1 − T_k) / n
    lines = [_s("HEHDT,0.0,T")]  # before the first fix: rejected
    for sec in range(3):
        lines.append(_s(f"GPZDA,1200{sec:02d}.00,01,01,2024,00,00"))
        lines += [_s(f"HEHDT,{sec + j / 4:.2f},T") for j in range(4)]
    rec = read_log(_write(tmp_path, lines), quantity="heading")
    ch = rec.channels["heading"]
    np.testing.assert_allclose(ch.t, np.arange(12) / 4.0)  # last interval: median fix step 1 s
    assert ch.t0 == datetime(2024, 1, 1, 12, 0, tzinfo=UTC)
    assert (
        rec.rejected[0].line == 1 and "before the first RMC/ZDA time fix" in rec.rejected[0].reason
    )
    with_fs = read_log(_write(tmp_path, lines, "b.log"), quantity="heading", fs=10.0)
    np.testing.assert_allclose(with_fs.channels["heading"].t[:5], [0, 0.1, 0.2, 0.3, 1.0])


def test_a_log_without_any_time_needs_fs(tmp_path):
    path = _write(tmp_path, [_s("HEHDT,1.0,T"), _s("HEHDT,2.0,T")])
    with pytest.raises(LogFormatError, match="no time source") as info:
        read_log(path)
    assert info.value.line is None and "fs=" in info.value.expected
    np.testing.assert_array_equal(read_log(path, fs=4.0).channels["heading"].t, [0.0, 0.25])


def test_missing_checksums_are_allowed_and_counted(tmp_path):
    lines = [f"{_iso(k)} $GPVTG,{200 + k}.0,T,,M,009.7,N,018.0,K" for k in range(3)]
    rec = read_log(_write(tmp_path, lines))
    assert rec.n_missing_checksum == 3 and rec.channels["course"].values.tolist() == [200, 201, 202]


def test_it_rejects_a_bad_checksum_rate_above_the_limit(tmp_path):
    lines = [_s(f"HEHDT,{k}.0,T", _iso(k)) for k in range(50)]
    lines[7] = lines[7][:-2] + "00"
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines))  # 1 of 50 = 2 % > 1 %: refused by default
    assert info.value.line == 8 and "max_bad_checksum_rate" in info.value.expected


def test_bad_checksums_within_the_limit_are_rejected_per_line(tmp_path):
    lines = [_s(f"HEHDT,{k}.0,T", _iso(k)) for k in range(200)]
    lines[7] = lines[7][:-2] + "00"
    rec = read_log(_write(tmp_path, lines))  # 1 of 200 = 0.5 % ≤ 1 %
    assert rec.n_bad_checksum == 1 and rec.rejected[0].line == 8
    assert rec.rejected[0].kind == "checksum" and "bad checksum *00" in rec.rejected[0].reason
    assert len(rec.channels["heading"]) == 199
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines, "b.log"), max_bad_checksum_rate=0.001)
    assert info.value.line == 8 and "1 of 200 sentences (0.5%) have a bad checksum" in str(
        info.value
    )


def test_it_rejects_duplicated_logger_time(tmp_path):
    lines = [_s("HEHDT,1.0,T", _iso(0)), _s("HEHDT,1.1,T", _iso(1)), _s("HEHDT,1.2,T", _iso(1))]
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines))
    assert info.value.line == 3 and "duplicated time" in info.value.message


def test_it_rejects_time_going_back(tmp_path):
    lines = [_s("HEHDT,1.0,T", _iso(k)) for k in (0, 1, 2, 1.5, 3)]
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines))
    assert info.value.line == 4 and info.value.expected == "strictly increasing time"


def test_it_rejects_a_gap_longer_than_max_gap_s(tmp_path):
    lines = [_s("HEHDT,1.0,T", _iso(k)) for k in (0, 1, 2, 9, 10)]
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines), max_gap_s=2.0)
    assert info.value.line == 4 and "gap of 7 s after line 3" in info.value.message


def test_a_line_without_the_logger_prefix_is_rejected(tmp_path):
    lines = [_s("HEHDT,1.0,T", _iso(0)), _s("HEHDT,1.1,T"), _s("HEHDT,1.2,T", _iso(1))]
    rec = read_log(_write(tmp_path, lines))
    assert [(r.line, r.kind) for r in rec.rejected] == [(2, "time")]


def test_it_rejects_a_log_with_nothing_usable_naming_the_first_bad_line(tmp_path):
    lines = ["# empty headings (like gpsd hemi.log)"] + [_s("GPHDT,,T", _iso(k)) for k in range(5)]
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines))
    assert info.value.line == 2 and "no usable heading or attitude data" in info.value.message
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines, "b.log"), quantity="roll")
    assert "no usable roll data" in info.value.message


def test_too_many_bad_fields_refuse_an_asked_quantity(tmp_path):
    lines = [_s("HEHDT,1.0,T", _iso(0))] + [_s("HEHDT,x,T", _iso(k)) for k in range(1, 4)]
    with pytest.raises(LogFormatError) as info:
        read_log(_write(tmp_path, lines), quantity="heading")
    assert info.value.line == 2 and "3 of 4 HDT sentences (75%)" in info.value.message
    rec = read_log(_write(tmp_path, [*lines, _s("HEROT,1.0,A", _iso(5))], "b.log"))
    assert "heading" not in rec.channels and any("heading dropped" in n for n in rec.notes)


def test_an_unknown_quantity_and_a_unit_option_are_refused(tmp_path):
    path = _write(tmp_path, [_s("HEHDT,1.0,T", _iso(0))])
    with pytest.raises(LogFormatError, match="quantity='yaw'"):
        read_log(path, quantity="yaw")
    with pytest.raises(LogFormatError, match="NMEA 0183 sends degrees"):
        read_log(path, unit="rad")


# --- the vectorised fast pass equals the sentence-by-sentence pass ----------------------------


def _by_pass(path, fast, **opts):
    """The record (or error text) of one NMEA pass; the sentence-by-sentence pass is the truth."""
    from analysis.readers import _read
    from analysis.readers._text import load

    try:
        return _read(load(path), "nmea", opts, fast=fast)
    except LogFormatError as exc:
        return str(exc)


def _same(a, b):
    from tests.analysis.test_readers import assert_same_record

    assert_same_record(a, b)


def _mixed_log(stamp):
    """Every kind the fast pass decodes, and every irregularity it must hand on."""
    out = []
    for k in range(40):
        s = stamp(k * 0.25)
        out += [
            _s(f"HEHDT,{(350 + k) % 360:.2f},T", s),
            _s(f"PSXN,23,0,{-1.5 + k / 10:.2f},{0.25 * k:.3f},{k * 9 % 360:.1f},{k / 100:.2f}", s),
            _s("GPGGA,120000.00,5000.0,N,00100.0,E,1,8,0.9,10.0,M,,,,", s),
            _s(f"INTHS,{k * 3 % 360}.5,{'A' if k % 5 else 'V'}", s),
            _s(f"TIROT,{k - 20:+.1f},A", s),
            _s(f"PASHR,12000{k % 10}.00,{k * 2}.0,T,{k / 10:.2f},-{k / 20:.2f},,", s),
            _s(f"GPVTG,{k}.0,T,,M,0.1,N,0.2,K,A", s),
        ]
    out[5] = out[5].replace("*", "*0") if "*" in out[5] else out[5]  # bad checksum layout
    out[9] = out[9].rsplit("*", 1)[0]  # no checksum
    out[12] = _s("HEHDT,,T", stamp(99))  # empty field, out of order stamp
    out[20] = _s("HEHDT,400.0,T", stamp(100))  # out of range
    out[27] = _s("HEHDT,1.-3,T", stamp(101))  # not a number
    out[30] = "# operator note"
    out[33] = "   " + out[33] + "  "  # padded
    out[40] = out[40].lower().replace("$hehdt", "$HEHDT")  # lower-case hex (maybe bad)
    out[44] = ""
    out[50] = _s("HEHDT,12.5,T")  # no prefix on a prefixed log
    out[60] = '{"class":"TPV"}'
    out[70] = _s("HEHDT,1e2,T", stamp(102))  # exponent: slow pass
    return out


STAMPS = {
    "iso-6": lambda t: _iso(t),
    "iso-4": lambda t: _iso(t)[:-3] + "Z",
    "iso-offset": lambda t: _iso(t)[:-1] + "+02:00",
    "iso-space-no-zone": lambda t: _iso(t)[:-1].replace("T", " "),
    "doy": lambda t: f"19+085:10:{int(t) // 60:02d}:{t % 60:06.3f}",
}


@pytest.mark.parametrize("style", sorted(STAMPS))
@pytest.mark.parametrize("quantity", [None, "heading", "roll"])
def test_fast_pass_gives_the_record_of_the_sentence_pass(tmp_path, style, quantity):
    path = _write(tmp_path, _mixed_log(STAMPS[style]), name=f"{style}.log")
    fast, slow = _by_pass(path, True, quantity=quantity), _by_pass(path, False, quantity=quantity)
    _same(fast, slow)


@pytest.mark.parametrize("block", [1, 7, 64])
@pytest.mark.parametrize("style", ["iso-6", "doy", "none"])
def test_fast_pass_in_blocks_gives_the_record_of_the_sentence_pass(
    tmp_path, monkeypatch, style, block
):
    # A long log is decoded in blocks of lines (memory); block edges fall inside the bad,
    # padded and reordered lines of the mixed log, and RMC fixes span the blocks.
    from analysis.readers import nmealog

    if style == "none":
        lines = []
        for k in range(30):
            lines.append(_s(f"GPRMC,1200{k:02d}.00,A,5000.0,N,00100.0,E,0.1,{k}.5,010324,,,A"))
            lines += [_s(f"HEHDT,{k + j / 10:.2f},T") for j in range(5)]
    else:
        lines = _mixed_log(STAMPS[style])
    path = _write(tmp_path, lines, name=f"{style}.log")
    slow = _by_pass(path, False)
    monkeypatch.setattr(nmealog, "FAST_BLOCK_LINES", block)
    _same(_by_pass(path, True), slow)


def test_fast_pass_with_rmc_fixes_and_no_prefix(tmp_path):
    lines = []
    for k in range(30):
        hh = f"1200{k:02d}.00"
        lines.append(_s(f"GPRMC,{hh},A,5000.0,N,00100.0,E,0.1,{k}.5,010324,,,A"))
        lines += [_s(f"HEHDT,{k + j / 10:.2f},T") for j in range(5)]
    lines.insert(0, _s("HEHDT,1.00,T"))  # before the first fix
    path = _write(tmp_path, lines, name="rmc.log")
    _same(_by_pass(path, True), _by_pass(path, False))
    rec = read_log(path)
    assert rec.timebase == "rmc-zda"
    # samples after fix k are at 12:00:k + j/5 s (evenly spread over the fix interval)
    np.testing.assert_allclose(np.diff(rec.channels["heading"].t)[:4], 0.2, atol=1e-12)
    assert rec.rejected[0].line == 1 and "before the first RMC/ZDA" in rec.rejected[0].reason


def test_nmea_channels_carry_the_file_line_of_each_sample(tmp_path):
    lines = [
        _s("HEHDT,10.0,T", _iso(0)),
        "# c",
        _s("HEHDT,11.0,T", _iso(1)),
        "",
        _s("HEHDT,,T", _iso(2)),
        _s("HEHDT,12.0,T", _iso(3)),
    ]
    rec = read_log(_write(tmp_path, lines))
    # counted by hand: samples on lines 1, 3, 6 (line 5 has an empty field)
    np.testing.assert_array_equal(rec.channels["heading"].lines, [1, 3, 6])
    np.testing.assert_array_equal(rec.channels["heading"].values, [10.0, 11.0, 12.0])


def test_fast_pass_values_are_the_decimals_written(tmp_path):
    # truth: float() of each field as written (the correctly rounded binary value)
    rng = np.random.default_rng(3)
    texts = [
        f"{v:.{d}f}" for v, d in zip(rng.uniform(0, 360, 500), rng.integers(0, 9, 500), strict=True)
    ]
    texts += ["+0.5", "-0.0", "007.250", ".5", "5.", "359.999999999"]
    texts = [t for t in texts if 0 <= float(t) <= 360]
    lines = [_s(f"HEHDT,{t},T", _iso(k)) for k, t in enumerate(texts)]
    rec = read_log(_write(tmp_path, lines))
    got = rec.channels["heading"].values
    np.testing.assert_array_equal(got, [float(t) for t in texts])
    assert np.signbit(got[texts.index("-0.0")])


@pytest.mark.slow  # > 10 s (--durations)
def test_real_logs_read_the_same_on_both_passes(real_data):
    for path in sorted(real_data.glob("*/*.log")):
        for quantity in (None, "heading"):
            _same(_by_pass(path, True, quantity=quantity), _by_pass(path, False, quantity=quantity))


EDGE_LOGS = {
    "all-bad-checksums": [_s(f"HEHDT,{k}.0,T", _iso(k))[:-2] + "00" for k in range(50)],
    "one-line": [_s("HEHDT,1.0,T", _iso(0))],
    "only-gga": [
        _s("GPGGA,120000.00,5000.0,N,00100.0,E,1,8,0.9,10.0,M,,,,", _iso(k)) for k in range(5)
    ],
    "only-comments": ["# a", "# b"],
    "no-prefix-fs": [_s(f"HEHDT,{k}.0,T") for k in range(10)],
    "all-empty-fields": [_s("HEHDT,,T", _iso(k)) for k in range(5)],
    "bad-prefix-dates": [
        _s("HEHDT,1.0,T", "2024-13-01T00:00:00.0Z"),
        _s("HEHDT,2.0,T", "2024-02-30T00:00:00.0Z"),
    ],
}


@pytest.mark.parametrize("name", sorted(EDGE_LOGS))
def test_edge_logs_read_or_fail_alike_on_both_passes(tmp_path, name):
    path = _write(tmp_path, EDGE_LOGS[name], name=f"{name}.log")
    opts = {"fs": 2.0} if name == "no-prefix-fs" else {}
    _same(_by_pass(path, True, **opts), _by_pass(path, False, **opts))


def test_an_invalid_logger_date_rejects_the_line_with_its_reason(tmp_path):
    lines = [
        _s("HEHDT,1.0,T", _iso(0)),
        _s("HEHDT,2.0,T", "2024-02-30T10:00:01.0Z"),
        _s("HEHDT,3.0,T", _iso(2)),
    ]
    rec = read_log(_write(tmp_path, lines))
    np.testing.assert_array_equal(rec.channels["heading"].values, [1.0, 3.0])
    (bad,) = rec.rejected
    assert (bad.line, bad.kind) == (2, "time")
    assert "'2024-02-30T10:00:01.0Z'" in bad.reason and "day is out of range" in bad.reason


def test_logs_of_uncommon_and_proprietary_kinds_read_alike_on_both_passes(tmp_path):
    lines = []
    for k in range(30):
        s = _iso(k)
        lines += [
            _s(f"PSXN,20,1,0,0,{k % 2}", s),
            _s(f"PSXN,22,{k / 10:.2f},0.1", s),
            _s(f"PPLAN,{k},1,2", s),
            _s(f"GPZDA,{120000 + k:06d}.00,01,03,2024,00,00", s),
            _s(f"GPRMC,{120000 + k:06d}.00,A,5000.0,N,00100.0,E,0.1,{k * 7 % 360}.5,010324,,,A", s),
            _s(f"PSTI,036,{120000 + k}.00,010324,{k}.0,1.5,-0.5,A", s),
            f"{s} $HEHDT,{k}.25,T",  # no checksum: accepted and counted as missing
        ]
    path = _write(tmp_path, lines, name="mixed2.log")
    fast, slow = _by_pass(path, True), _by_pass(path, False)
    _same(fast, slow)
    assert fast.n_missing_checksum == 30
    assert fast.sentence_counts["PSXN,20"] == 30 and fast.sentence_counts["PPLAN"] == 30


def test_rmc_and_zda_fixes_without_prefixes_read_alike_on_both_passes(tmp_path):
    lines = []
    for k in range(40):
        hms = f"1200{k:02d}.{k * 37 % 1000:03d}"
        if k % 3:
            lines.append(_s(f"GPRMC,{hms},A,5000.0,N,00100.0,E,0.1,{k}.5,010324,,,A"))
        else:
            lines.append(_s(f"GPZDA,{hms},01,03,2024,00,00"))
        lines += [_s(f"HEHDT,{k + j / 10:.2f},T") for j in range(4)]
    lines[10] = _s("GPRMC,115959.00,A,5000.0,N,00100.0,E,0.1,3.5,010324,,,A")  # goes back
    lines[15] = _s("GPRMC,120003.00,V,5000.0,N,00100.0,E,0.1,3.5,010324,,,A")  # status V
    lines[20] = _s("GPZDA,120004.00,31,02,2024,00,00")  # 31 February
    lines[25] = _s("GPRMC,120005.1234567891,A,5000.0,N,00100.0,E,0.1,,010324,,,A")  # 10 decimals
    path = _write(tmp_path, lines, name="fixes.log")
    for quantity in (None, "heading", "course"):
        _same(_by_pass(path, True, quantity=quantity), _by_pass(path, False, quantity=quantity))
    rec = read_log(path)
    assert rec.timebase == "rmc-zda"
    assert any("time fix unusable" in r.reason for r in rec.rejected if r.line == 21)
