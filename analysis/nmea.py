"""NMEA 0183 sentence decoding for heading and attitude logs.

The standard talker sentences (HDT, HDG, HDM, ROT, VTG, RMC, ZDA) and Seapath ``$PSXN,23`` are
split into fields by :mod:`pynmea2`; the sentences the released pynmea2 does not know, or knows
only in one variant, have small decoders here: ``THS``, ``XDR`` (transducer groups located by
their name, so that malformed groups do not shift the others), ``$PASHR`` (the OxTS/Hemisphere
attitude variant and the Ashtech ``$PASHR,ATT`` variant), ``$PTNTHTM`` (True North compass) and
``$PSTI,036`` (SkyTraq heading/pitch/roll).

Every number goes through :func:`parse_number`, which refuses anything that is not a plain
decimal (``-1.-3``, ``1,5``, ``nan``); a refused field becomes a *problem* of the sentence with a
reason, never an exception, so that a reader can keep the rest of the log.

References
----------
.. [1] NMEA 0183 Standard for Interfacing Marine Electronic Devices, version 4.11, National
       Marine Electronics Association, 2018 (sentences HDT, HDG, HDM, THS, ROT, VTG, RMC, ZDA,
       XDR; checksum: XOR of the characters between ``$`` and ``*``).
.. [2] Kongsberg Seapath 330 instruction manual: ``$PSXN,23`` roll, pitch, heading, heave.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from functools import reduce
from operator import xor
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pynmea2

__all__ = [
    "QUANTITY_UNITS",
    "SOURCE_PRIORITY",
    "Decoded",
    "Sentence",
    "decode_sentence",
    "nmea_checksum",
    "parse_logger_prefix",
    "parse_number",
    "split_sentence",
]

#: Unit of each quantity a decoder can produce. Angles are in degrees as NMEA 0183 sends them.
QUANTITY_UNITS: dict[str, str] = {
    "heading": "deg",
    "roll": "deg",
    "pitch": "deg",
    "course": "deg",
    "heave": "m",
    "rot": "deg/min",
}

#: For each quantity, the sentence kinds that carry it, best first. A reader uses the first
#: kind present in a log unless told otherwise. HDG/HDM/PTNTHTM headings are magnetic.
SOURCE_PRIORITY: dict[str, tuple[str, ...]] = {
    "heading": ("HDT", "THS", "PSXN,23", "PASHR", "PSTI,036", "HDG", "HDM", "PTNTHTM"),
    "roll": ("PSXN,23", "PASHR", "XDR", "PSTI,036", "PTNTHTM"),
    "pitch": ("PSXN,23", "PASHR", "XDR", "PSTI,036", "PTNTHTM"),
    "heave": ("PSXN,23", "PASHR"),
    "rot": ("ROT",),
    "course": ("VTG", "RMC"),
}

# Closed ranges a decoded value must lie in (deg); a value outside is a problem of the line.
_RANGES: dict[str, tuple[float, float]] = {
    "heading": (0.0, 360.0),
    "course": (0.0, 360.0),
    "roll": (-180.0, 180.0),
    "pitch": (-90.0, 90.0),
}

# XDR transducer names of angular displacement and the quantity each means.
_XDR_NAMES = {"HEEL": "roll", "ROLL": "roll", "TRIM": "pitch", "PTCH": "pitch", "PITCH": "pitch"}

_NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_ADDRESS_RE = re.compile(r"[A-Z0-9]{3,}")
_HEX2_RE = re.compile(r"[0-9A-Fa-f]{2}")
_ISO_RE = re.compile(
    r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})(?:[.,](\d+))?"
    r"(Z|[+-]\d{2}:?\d{2})?\s+(\S.*)"
)
_DOY_RE = re.compile(r"(\d{2})\+(\d{3}):(\d{2}):(\d{2}):(\d{2})(?:\.(\d+))?\s+(\S.*)")
_HMS_RE = re.compile(r"(\d{2})(\d{2})(\d{2})(?:\.(\d+))?")


@dataclass(frozen=True)
class Sentence:
    """One NMEA 0183 sentence split into its parts.

    Attributes
    ----------
    text : str
        The sentence from ``$``/``!`` to the end of the checksum, stripped.
    address : str
        The address field as written: ``"HEHDT"``, ``"24HDG"``, ``"PSXN"``, ``"PTNTHTM"``.
    talker : str
        Two-character talker ID (letters or digits); ``""`` for proprietary sentences.
    kind : str
        The sentence type used to choose a decoder: ``"HDT"``, ``"XDR"``, ``"PASHR"``,
        ``"PTNTHTM"``; for ``$PSXN`` and ``$PSTI`` the message number is kept,
        ``"PSXN,23"``, ``"PSTI,036"``.
    key : str
        The name under which a log's sentences are counted: the address, plus the message
        number for PSXN/PSTI (``"HEHDT"``, ``"PSXN,23"``).
    fields : tuple of str
        The data fields after the address.
    checksum : str or None
        The two hex digits after ``*`` as written (either case), None when there is none.
    checksum_ok : bool or None
        Whether `checksum` equals :func:`nmea_checksum` of the body; None when absent.
    """

    text: str
    address: str
    talker: str
    kind: str
    key: str
    fields: tuple[str, ...]
    checksum: str | None
    checksum_ok: bool | None


@dataclass
class Decoded:
    """What one sentence says about heading/attitude and time.

    Attributes
    ----------
    kind : str
        The sentence kind (see :class:`Sentence`).
    values : dict
        Quantity (``"heading"``, ``"roll"``, ``"pitch"``, ``"heave"``, ``"rot"``, ``"course"``)
        to value, in the unit of :data:`QUANTITY_UNITS`.
    problems : dict
        Quantity to the reason its field was refused (empty field, non-numeric, out of range,
        status flag saying "not valid").
    fix : datetime or None
        UTC time and date carried by RMC and ZDA sentences.
    fix_problem : str or None
        Why an RMC/ZDA time could not be read.
    """

    kind: str
    values: dict[str, float] = field(default_factory=dict)
    problems: dict[str, str] = field(default_factory=dict)
    fix: datetime | None = None
    fix_problem: str | None = None


def nmea_checksum(body: str) -> str:
    """NMEA 0183 checksum of a sentence body.

    Parameters
    ----------
    body : str
        The characters between ``$`` (or ``!``) and ``*``, both excluded.

    Returns
    -------
    str
        Two upper-case hex digits: the bitwise XOR of the body's bytes, :math:`c =
        b_1 \\oplus b_2 \\oplus \\dots \\oplus b_n` [1]_.

    Examples
    --------
    >>> nmea_checksum("HEHDT,218.53,T")
    '12'
    """
    return f"{reduce(xor, body.encode('ascii', 'replace'), 0):02X}"


def split_sentence(text: str) -> Sentence:
    """Split one NMEA 0183 sentence and verify its checksum.

    Parameters
    ----------
    text : str
        A sentence starting with ``$`` or ``!``, with or without ``*hh``.

    Returns
    -------
    Sentence

    Raises
    ------
    ValueError
        When `text` does not start with ``$``/``!`` or has no valid address field.
    """
    text = text.strip()
    if not text or text[0] not in "$!":
        raise ValueError("does not start with '$' or '!'")
    star = text.rfind("*")
    if star >= 0:
        body, checksum = text[1:star], text[star + 1 :].strip()
        ok = bool(_HEX2_RE.fullmatch(checksum)) and checksum.upper() == nmea_checksum(body)
    else:
        body, checksum, ok = text[1:], None, None
    parts = body.split(",")
    address = parts[0]
    if not _ADDRESS_RE.fullmatch(address):
        raise ValueError(f"address field {address!r} is not 3 or more letters/digits")
    fields = tuple(parts[1:])
    if address.startswith("P"):
        talker, kind = "", address
        if address in ("PSXN", "PSTI") and fields:
            kind = f"{address},{fields[0]}"
        key = kind
    else:
        talker, kind, key = address[:-3], address[-3:], address
    return Sentence(text, address, talker, kind, key, fields, checksum, ok)


def parse_number(text: str) -> float:
    """Strictly parse a decimal number field.

    Parameters
    ----------
    text : str
        A field such as ``"218.53"``, ``"+00.39"``, ``"-0003.0"``.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        For an empty field or anything but an optionally signed decimal (``"-1.-3"``,
        ``"1,5"``, ``"nan"``, ``"inf"``), with a message that quotes the field.
    """
    text = text.strip()
    if not text:
        raise ValueError("empty field")
    if not _NUMBER_RE.fullmatch(text):
        raise ValueError(f"{text!r} is not a number")
    return float(text)


def parse_logger_prefix(line: str) -> tuple[datetime | None, str, str | None]:
    """Split a data logger's timestamp from the sentence that follows it.

    Parameters
    ----------
    line : str
        One stripped line of a log.

    Returns
    -------
    stamp : datetime or None
        The UTC instant written by the logger; None when the line has no prefix.
    rest : str
        The line after the prefix (the whole line when there is none).
    style : {"iso8601", "doy", None}
        ``"iso8601"`` for ``2014-08-01T00:00:00.183000Z`` (any number of decimals, ``Z``, an
        offset or none — a naive stamp is taken as UTC); ``"doy"`` for the OpenRVDAS
        two-digit-year day-of-year form ``19+085:10:05:54.447`` (year 2000 + YY).

    Raises
    ------
    ValueError
        For an ISO-8601 prefix that is not a valid date and time (month 13, 30 February,
        hour 24…), naming the stamp.
    """
    if line[:1].isdigit():
        m = _ISO_RE.fullmatch(line)
        if m:
            year, mon, day, hh, mm, ss, frac, tz, rest = m.groups()
            try:
                stamp = datetime(
                    int(year), int(mon), int(day), int(hh), int(mm), int(ss), tzinfo=UTC
                )
            except ValueError as exc:
                raise ValueError(f"logger timestamp {line.split()[0]!r}: {exc}") from None
            if frac:
                stamp += timedelta(microseconds=round(int(frac[:7].ljust(7, "0")) / 10))
            if tz and tz != "Z":
                sign = 1 if tz[0] == "+" else -1
                digits = tz[1:].replace(":", "")
                stamp -= sign * timedelta(hours=int(digits[:2]), minutes=int(digits[2:]))
            return stamp, rest, "iso8601"
        m = _DOY_RE.fullmatch(line)
        if m:
            yy, doy, hh, mm, ss, frac, rest = m.groups()
            micro = round(int(frac[:7].ljust(7, "0")) / 10) if frac else 0
            stamp = datetime(2000 + int(yy), 1, 1, tzinfo=UTC) + timedelta(
                days=int(doy) - 1,
                hours=int(hh),
                minutes=int(mm),
                seconds=int(ss),
                microseconds=micro,
            )
            return stamp, rest, "doy"
    return None, line, None


def decode_sentence(sentence: Sentence) -> Decoded | None:
    """Decode the heading, attitude and time content of one sentence.

    Parameters
    ----------
    sentence : Sentence
        From :func:`split_sentence`; its checksum is not looked at here.

    Returns
    -------
    Decoded or None
        None for sentence kinds that carry none of the quantities of :data:`QUANTITY_UNITS`
        nor a time fix (GGA, GSV, MWV, ``$PSXN,20``...).

    Notes
    -----
    Fields used, numbered from 1 after the address [1]_ [2]_:

    - HDT 1 heading true; HDG 1 magnetic sensor heading (deviation and variation are not
      applied); HDM 1 heading magnetic; THS 1 heading true, 2 mode (``V`` = not valid);
    - ROT 1 rate of turn, deg/min (negative: to port), 2 status (``V`` = not valid);
    - VTG 1 course over ground true; RMC 1 time, 2 status, 8 course true, 9 date ``ddmmyy``;
      ZDA 1 time, 2 day, 3 month, 4 year (two-digit years are taken as 20YY);
    - ``$PSXN,23`` 2 roll, 3 pitch, 4 heading true, 5 heave (m);
    - ``$PASHR`` 1 time, 2 heading, 3 ``T``, 4 roll, 5 pitch, 6 heave; ``$PASHR,ATT`` 2 time,
      3 heading, 4 pitch, 5 roll;
    - XDR groups (type, value, unit, name): a group named HEEL/ROLL gives roll,
      TRIM/PTCH/PITCH gives pitch; type must be ``A`` (angular) and unit ``D`` (degrees);
    - ``$PTNTHTM`` 1 heading, 2 status, 3 pitch, 4 status, 5 roll, 6 status (``N`` = normal);
    - ``$PSTI,036`` 4 heading, 5 pitch, 6 roll, 7 mode (``N`` = not valid).

    A decoded angle outside its range (heading and course [0, 360], roll [−180, 180],
    pitch [−90, 90] deg) is a problem, not a value.
    """
    decoder = _DECODERS.get(sentence.kind)
    if decoder is None:
        return None
    out = Decoded(sentence.kind)
    decoder(sentence, out)
    return out


# --- decoders ------------------------------------------------------------------------------


def _put(out: Decoded, quantity: str, raw: str, what: str | None = None) -> None:
    """Store one field as `quantity`, or the reason it is refused."""
    name = what or quantity
    try:
        value = parse_number(raw)
    except ValueError as exc:
        out.problems[quantity] = f"{name} field: {exc}"
        return
    bounds = _RANGES.get(quantity)
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        out.problems[quantity] = f"{name} {raw.strip()} outside [{bounds[0]:g}, {bounds[1]:g}] deg"
        return
    out.values[quantity] = value


def _field(fields: tuple[str, ...], i: int) -> str:
    return fields[i] if i < len(fields) else ""


def _pynmea_fields(sentence: Sentence) -> pynmea2.NMEASentence | None:
    """Let pynmea2 split the sentence (without checksum: it was verified by the caller)."""
    import pynmea2  # on first use: a log of common sentences is decoded without it

    body = f"${sentence.address}," + ",".join(sentence.fields)
    try:
        return pynmea2.parse(body, check=False)
    except (pynmea2.ParseError, ValueError, AttributeError, TypeError):
        return None


def _named(msg: pynmea2.NMEASentence, name: str) -> str:
    i = type(msg).name_to_idx[name]
    return msg.data[i] if i < len(msg.data) else ""


def _pynmea_decoder(**names: str):
    """Decoder reading pynmea2's named fields; ``names`` maps quantity → pynmea2 field name."""

    def decode(sentence: Sentence, out: Decoded) -> None:
        msg = _pynmea_fields(sentence)
        if msg is None:
            for quantity in names:
                out.problems[quantity] = f"{sentence.kind} sentence not understood by pynmea2"
            return
        for quantity, name in names.items():
            _put(out, quantity, _named(msg, name))

    return decode


def _status_ok(out: Decoded, quantities, flag: str, bad: str, what: str) -> bool:
    if flag.strip().upper() in bad:
        for quantity in quantities:
            out.problems[quantity] = f"{what} {flag.strip()!r} (data not valid)"
        return False
    return True


def _decode_ths(s: Sentence, out: Decoded) -> None:
    if _status_ok(out, ("heading",), _field(s.fields, 1), "V", "mode"):
        _put(out, "heading", _field(s.fields, 0))


def _decode_rot(s: Sentence, out: Decoded) -> None:
    msg = _pynmea_fields(s)
    status = _named(msg, "status") if msg is not None else _field(s.fields, 1)
    if _status_ok(out, ("rot",), status, "V", "status"):
        _put(out, "rot", _named(msg, "rate_of_turn") if msg is not None else _field(s.fields, 0))


def _decode_rmc(s: Sentence, out: Decoded) -> None:
    msg = _pynmea_fields(s)
    if msg is None:
        out.fix_problem = "RMC sentence not understood by pynmea2"
        return
    if _status_ok(out, ("course",), _named(msg, "status"), "V", "status"):
        _put(out, "course", _named(msg, "true_course"), "course")
    date = _named(msg, "datestamp").strip()
    if len(date) == 6 and date.isdigit():
        _set_fix(out, _named(msg, "timestamp"), int(date[:2]), int(date[2:4]), int(date[4:]))
    else:
        out.fix_problem = f"RMC date {date!r} is not ddmmyy"


def _decode_zda(s: Sentence, out: Decoded) -> None:
    msg = _pynmea_fields(s)
    if msg is None:
        out.fix_problem = "ZDA sentence not understood by pynmea2"
        return
    try:
        day, month, year = (int(parse_number(_named(msg, n))) for n in ("day", "month", "year"))
    except ValueError as exc:
        out.fix_problem = f"ZDA date field: {exc}"
        return
    _set_fix(out, _named(msg, "timestamp"), day, month, year)


def _set_fix(out: Decoded, hms: str, day: int, month: int, year: int) -> None:
    m = _HMS_RE.fullmatch(hms.strip())
    if not m:
        out.fix_problem = f"time {hms!r} is not hhmmss.ss"
        return
    hh, mm, ss, frac = m.groups()
    if year < 100:
        year += 2000
    try:
        fix = datetime(year, month, day, tzinfo=UTC) + timedelta(
            hours=int(hh), minutes=int(mm), seconds=int(ss)
        )
    except ValueError as exc:
        out.fix_problem = f"date {day:02d}.{month:02d}.{year}: {exc}"
        return
    if frac:
        fix += timedelta(microseconds=round(int(frac[:7].ljust(7, "0")) / 10))
    out.fix = fix


def _decode_pashr(s: Sentence, out: Decoded) -> None:
    f = s.fields
    if _field(f, 0).upper() == "ATT":
        _put(out, "heading", _field(f, 2))
        _put(out, "pitch", _field(f, 3))
        _put(out, "roll", _field(f, 4))
        return
    if _field(f, 0)[:1].isalpha():
        for quantity in ("heading", "roll", "pitch"):
            out.problems[quantity] = f"$PASHR,{_field(f, 0)} variant carries no attitude"
        return
    _put(out, "heading", _field(f, 1))
    _put(out, "roll", _field(f, 3))
    _put(out, "pitch", _field(f, 4))
    if _field(f, 5).strip():
        _put(out, "heave", _field(f, 5))


def _decode_xdr(s: Sentence, out: Decoded) -> None:
    f = s.fields
    for i, name in enumerate(f):
        quantity = _XDR_NAMES.get(name.strip().upper())
        if quantity is None or quantity in out.values or quantity in out.problems:
            continue
        if i < 3:
            out.problems[quantity] = f"XDR group {name} has no type/value/unit before it"
            continue
        kind, raw, unit = f[i - 3].strip().upper(), f[i - 2], f[i - 1].strip().upper()
        if kind != "A" or unit != "D":
            out.problems[quantity] = (
                f"XDR group {name}: type {kind!r} unit {unit!r}, not angular in degrees"
            )
            continue
        _put(out, quantity, raw, f"XDR {name}")


def _decode_ptnthtm(s: Sentence, out: Decoded) -> None:
    f = s.fields
    for quantity, i in (("heading", 0), ("pitch", 2), ("roll", 4)):
        status = _field(f, i + 1).strip().upper()
        if status not in ("", "N"):
            out.problems[quantity] = f"{quantity} status {status!r} (not normal)"
            continue
        _put(out, quantity, _field(f, i))


def _decode_psti036(s: Sentence, out: Decoded) -> None:
    f = s.fields
    if _status_ok(out, ("heading", "pitch", "roll"), _field(f, 6), "NV", "mode"):
        _put(out, "heading", _field(f, 3))
        _put(out, "pitch", _field(f, 4))
        _put(out, "roll", _field(f, 5))


_DECODERS = {
    "HDT": _pynmea_decoder(heading="heading"),
    "HDG": _pynmea_decoder(heading="heading"),
    "HDM": _pynmea_decoder(heading="heading"),
    "VTG": _pynmea_decoder(course="true_track"),
    "PSXN,23": _pynmea_decoder(roll="roll", pitch="pitch", heading="head", heave="heave"),
    "THS": _decode_ths,
    "ROT": _decode_rot,
    "RMC": _decode_rmc,
    "ZDA": _decode_zda,
    "PASHR": _decode_pashr,
    "XDR": _decode_xdr,
    "PTNTHTM": _decode_ptnthtm,
    "PSTI,036": _decode_psti036,
}
