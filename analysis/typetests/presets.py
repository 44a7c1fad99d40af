"""Limits of the type tests: value, clause, standard, edition and whether the text is a draft.

One :class:`Limit` per requirement; :data:`PRESETS` maps ``(test, preset)`` to the limits a
test applies. ``value`` is in ``unit``; ``per_sec_latitude`` multiplies it by ``sec φ`` and
``per_field`` divides a numerator by the horizontal field ``H`` in µT (ISO 25862's
``(108/H)°``). A ``value`` of None means the clause's number is not held here: the test
then needs an explicit limit. ``draft`` marks a value read from a draft (ISO/DIS); ``note``
says where a value came from when it was not read in the clause itself.

Sources read (2026-12): ISO 22090-1:2002 clauses 3.10–3.11, 5.3.2–5.3.4; IMO A.821(19)
Annex 4.1.1–4.1.3 and 4.2.3; ISO/DIS 22090-1:2025 (2025-06-05) table of contents (5.8.2,
5.8.3, 6.13.2, 6.13.3, Annex A); ISO 22090-2:2014 test text (static error on ≥ 4
equidistant headings, ±1.0° (95 %); platform at 20°/s; card deflected 90°); ISO/DIS
25862 (2006) 4.5.3 (friction) and 4.5.4 (swirl). MSC.116(73) Annex definitions 3.5–3.6
were read; its accuracy numbers are those the issue quotes and ISO 22090-1 repeats, and its
clause number for them is marked unverified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from analysis.typetests._common import TypeTestError, overall

__all__ = ["PRESETS", "TESTS", "Limit", "default_preset", "limits", "preset_names"]

_MSC116: tuple[str, str] = ("IMO MSC.116(73)", "adopted 2000-12-05")
_ISO1: tuple[str, str] = ("ISO 22090-1", "2002 (1st ed.)")
_ISO1_DIS: tuple[str, str] = ("ISO/DIS 22090-1", "2025-06-05 (DIS)")
_ISO2: tuple[str, str] = ("ISO 22090-2", "2014")
_A821: tuple[str, str] = ("IMO A.821(19)", "adopted 1995-11-23")
_ISO25862: tuple[str, str] = (
    "ISO/DIS 25862",
    "2006 (DIS; published as ISO 25862:2009, 2nd ed. 2019)",
)
_UNVERIFIED = "clause number not checked against the resolution's text"


@dataclass(frozen=True)
class Limit:
    """One requirement of a standard.

    Attributes
    ----------
    quantity : str
        What is limited (``"follow_up_error"``, ``"settle_point_error"``…).
    value : float or None
        The limit in `unit` (before sec φ or 1/H); None when not held here.
    unit : str
        ``"deg"``, ``"s"``, ``"Hz"``.
    standard, edition, clause : str
        Where the requirement is written.
    draft : bool
        The value was read from a draft (DIS), not a published edition.
    sense : {"max", "min"}
        ``"max"``: the quantity shall not exceed the limit; ``"min"``: shall reach it.
    rate_band_dps : (float, float) or None
        Follow-up: the turn rates the limit applies to, °/s.
    per_sec_latitude : bool
        The limit is ``value·sec φ``.
    per_field : bool
        The limit is ``value/H``, H the horizontal field in µT.
    note : str
    """

    quantity: str
    value: float | None
    unit: str
    standard: str
    edition: str
    clause: str
    draft: bool = False
    sense: str = "max"
    rate_band_dps: tuple[float, float] | None = None
    per_sec_latitude: bool = False
    per_field: bool = False
    note: str = ""

    def value_at(
        self,
        *,
        latitude_deg: float | None = None,
        field_ut: float | None = None,
        override: float | None = None,
    ) -> float:
        """The limit that applies: ``value``, times ``sec φ``, over ``H``, or `override`.

        Raises
        ------
        TypeTestError
            ``limit_unknown`` (no value and no override), ``latitude_required``,
            ``field_required`` (or a latitude ≥ 90°, a field ≤ 0).
        """
        if override is not None:
            return float(override)
        if self.value is None:
            raise TypeTestError(
                f"the limit on {self.quantity} ({self.standard} {self.clause}) is not held "
                "here: give it explicitly",
                code="limit_unknown",
                params={"quantity": self.quantity, "clause": self.clause},
            )
        v = float(self.value)
        if self.per_sec_latitude:
            if latitude_deg is None or not abs(latitude_deg) < 89.0:
                raise TypeTestError(
                    f"the limit on {self.quantity} is {v:g}°·sec φ: give a latitude below 89°",
                    code="latitude_required",
                    params={"latitude_deg": latitude_deg},
                )
            v /= math.cos(math.radians(latitude_deg))
        if self.per_field:
            if field_ut is None or not field_ut > 0:
                raise TypeTestError(
                    f"the limit on {self.quantity} is ({v:g}/H)°: give the horizontal field "
                    "H in µT",
                    code="field_required",
                    params={"field_ut": field_ut},
                )
            v /= float(field_ut)
        return v

    def source(self) -> str:
        """``"<standard>:<edition> <clause>"`` with ``(draft)`` when it is one."""
        text = f"{self.standard} ({self.edition}) {self.clause}"
        return f"{text} (draft)" if self.draft else text


def _follow(
    std: tuple[str, str], clause: str, *, draft: bool = False, note: str = ""
) -> tuple[Limit, ...]:
    return (
        Limit(
            "follow_up_error", 0.5, "deg", *std, clause, draft, rate_band_dps=(0.0, 10.0), note=note
        ),
        Limit(
            "follow_up_error",
            1.5,
            "deg",
            *std,
            clause,
            draft,
            rate_band_dps=(10.0, 20.0),
            note=note,
        ),
    )


def _settling(std: tuple[str, str], clauses: tuple[str, ...], note: str = "") -> tuple[Limit, ...]:
    _band, time_, spe, rms, rep = clauses
    return (
        Limit(
            "settle_band",
            0.7,
            "deg",
            *_ISO1,
            "3.10",
            note="three readings 30 min apart within a band of 0.7°",
        ),
        Limit("settling_time", 6 * 3600.0, "s", *std, time_, note=note),
        Limit("settle_point_error", 0.75, "deg", *std, spe, per_sec_latitude=True, note=note),
        Limit("settle_rms", 0.25, "deg", *std, rms, per_sec_latitude=True, note=note),
        Limit("repeatability", 0.25, "deg", *std, rep, per_sec_latitude=True, note=note),
    )


#: ``(test, preset) -> limits``. Tests: see :data:`TESTS`.
PRESETS: dict[tuple[str, str], tuple[Limit, ...]] = {
    ("follow_up", "msc116"): _follow(_MSC116, "Annex 5 (accuracy)", note=_UNVERIFIED),
    ("follow_up", "iso22090-1"): _follow(_ISO1, "5.3.4"),
    ("follow_up", "iso22090-2"): _follow(
        _ISO2,
        "test with the platform at 20°/s (refers to 5.5)",
        note="values of MSC.116(73)/ISO 22090-1 5.3.4; ISO 22090-2 5.5's own numbers not read",
    ),
    ("course_change", "iso22090-1"): (
        Limit("transient_error", 4.5, "deg", *_ISO1, "5.3.3", note="180° at up to 20°/s, 20 kn"),
        Limit("turn_rate", 20.0, "deg/s", *_ISO1, "5.3.3", note="maximum rate of the turn"),
    ),
    ("course_change", "a821-hsc"): (
        Limit(
            "transient_error",
            3.0,
            "deg",
            *_A821,
            "Annex 4.2.3",
            note="180° at up to 20°/s, 70 kn (high-speed craft)",
        ),
        Limit("turn_rate", 20.0, "deg/s", *_A821, "Annex 4.2.3"),
    ),
    ("settling", "a821"): _settling(
        _A821, ("3.10", "Annex 4.1.1", "Annex 4.1.2", "Annex 4.1.2", "Annex 4.1.3")
    ),
    ("settling", "iso22090-1"): _settling(
        _ISO1,
        ("3.10", "5.2 / 6.2", "5.2 / 6.3", "5.2 / 6.3", "5.2 / 6.4"),
        note="sub-clause of 5.2 not checked; the numbers are A.821(19) 4.1.1–4.1.3's",
    ),
    ("static", "msc116"): (
        Limit("static_error", 1.0, "deg", *_MSC116, "Annex 5 (accuracy)", note=_UNVERIFIED),
    ),
    ("static", "iso22090-2"): (
        Limit("static_error_95", 1.0, "deg", *_ISO2, "5.3 (test: ≥ 4 equidistant headings)"),
    ),
    ("static", "iso25862-a"): (
        Limit(
            "static_error",
            0.5,
            "deg",
            *_ISO25862,
            "class A",
            draft=True,
            note="class A ±0.5° (A.382(X), ISO 449 as quoted); clause not read",
        ),
    ),
    ("static", "iso25862-b"): (
        Limit(
            "static_error",
            1.5,
            "deg",
            *_ISO25862,
            "class B",
            draft=True,
            note="class B ±1.5° (ISO 613 as quoted); clause not read",
        ),
    ),
    ("dynamic", "msc116"): (
        Limit("amplitude", 1.5, "deg", *_MSC116, "Annex 5 (accuracy)", note=_UNVERIFIED),
        Limit(
            "amplitude_above_0.033hz", 0.5, "deg", *_MSC116, "Annex 5 (accuracy)", note=_UNVERIFIED
        ),
    ),
    ("dynamic", "iso22090-1"): (
        Limit("amplitude", 1.5, "deg", *_ISO1, "5.3.2", per_sec_latitude=True),
        Limit("amplitude_above_0.033hz", 0.5, "deg", *_ISO1, "5.3.2"),
    ),
    ("output", "msc116"): (
        Limit("transmission_error", 0.2, "deg", *_MSC116, "3.5 / Annex 5", note=_UNVERIFIED),
        Limit("power_fail_alert", None, "", *_ISO1_DIS, "5.8.2, 6.13.2, Annex A", draft=True),
        Limit("system_fault_alert", None, "", *_ISO1_DIS, "5.8.3, 6.13.3, Annex A", draft=True),
    ),
    ("output", "a821-hsc"): (
        Limit("transmission_error", 0.2, "deg", *_MSC116, "3.5 / Annex 5", note=_UNVERIFIED),
        Limit(
            "sentence_rate",
            10.0,
            "Hz",
            *_A821,
            "digital output, 10 readings/s",
            sense="min",
            note="clause as quoted by a review (6.11.2); not read",
        ),
        Limit("power_fail_alert", None, "", *_ISO1_DIS, "5.8.2, 6.13.2, Annex A", draft=True),
        Limit("system_fault_alert", None, "", *_ISO1_DIS, "5.8.3, 6.13.3, Annex A", draft=True),
    ),
    ("swirl", "iso25862-a"): (
        Limit(
            "swirl_error",
            108.0,
            "deg",
            *_ISO25862,
            "4.5.4 (6°/s through 180°)",
            draft=True,
            per_field=True,
        ),
    ),
    ("friction", "iso25862-a"): (
        Limit(
            "friction_error", 3.0, "deg", *_ISO25862, "4.5.3, table 8", draft=True, per_field=True
        ),
    ),
    ("friction", "iso25862-b"): (
        Limit(
            "friction_error", 9.0, "deg", *_ISO25862, "4.5.3, table 8", draft=True, per_field=True
        ),
    ),
    ("card_settling", "iso22090-2"): (
        Limit(
            "card_settling_time",
            None,
            "s",
            *_ISO2,
            "5.6 (card deflected 90°, within 1°)",
            note="the number of 5.6 is not held here: give the limit",
        ),
    ),
    ("speed_error", "iso22090-1"): (
        Limit("residual_speed_error", 0.35, "deg", *_ISO1, "5.3.3 (20 kn)", per_sec_latitude=True),
    ),
    ("speed_error", "a821-hsc"): (
        Limit(
            "residual_speed_error",
            0.25,
            "deg",
            *_A821,
            "Annex 4.2.3 (70 kn)",
            per_sec_latitude=True,
        ),
    ),
}

#: The tests that have presets.
TESTS = tuple(dict.fromkeys(t for t, _ in PRESETS))
_DEFAULTS = {
    "follow_up": "iso22090-1",
    "course_change": "iso22090-1",
    "settling": "a821",
    "static": "msc116",
    "dynamic": "msc116",
    "output": "msc116",
    "swirl": "iso25862-a",
    "friction": "iso25862-a",
    "card_settling": "iso22090-2",
    "speed_error": "iso22090-1",
}


def preset_names(test: str) -> tuple[str, ...]:
    """The presets of `test`."""
    return tuple(p for t, p in PRESETS if t == test)


def default_preset(test: str) -> str:
    """The preset a test uses when none is named."""
    return _DEFAULTS[test]


def outcome(test: str, preset: str | None, checks) -> dict:
    """The fields every result of `test` ends with: its ``checks`` (a tuple), their
    ``verdict`` (:func:`~analysis.typetests._common.overall`) and the ``preset`` it ran
    under (the default when none was named)."""
    checks = tuple(checks)
    return {"checks": checks, "verdict": overall(checks), "preset": preset or default_preset(test)}


def limits(test: str, preset: str | None = None) -> dict[str, Limit]:
    """``{quantity: Limit}`` of a preset (follow-up: keys ``follow_up_error@lo-hi``).

    Raises
    ------
    TypeTestError
        ``unknown_preset``: not a preset of `test` (the message lists them).
    """
    preset = preset or default_preset(test)
    try:
        found = PRESETS[(test, preset)]
    except KeyError:
        raise TypeTestError(
            f"unknown preset {preset!r} for {test} (expected one of "
            f"{', '.join(preset_names(test))})",
            code="unknown_preset",
            params={"test": test, "preset": preset},
        ) from None
    out = {}
    for lim in found:
        key = lim.quantity
        if lim.rate_band_dps is not None:
            key = f"{key}@{lim.rate_band_dps[0]:g}-{lim.rate_band_dps[1]:g}"
        out[key] = lim
    return out
