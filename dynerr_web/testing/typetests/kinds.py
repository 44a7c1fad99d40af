"""The type tests the web layer plans and analyses, and what each reads.

One :class:`Kind` per test of :mod:`analysis.typetests` that is made from a record:
``follow_up``, ``course_change``, ``settling``, ``static``, ``dynamic`` (band peak),
``output``, ``swirl``, ``card_settling``, ``friction``, ``speed_error``. Its ``test`` is the key of
:data:`analysis.typetests.presets.PRESETS`; ``files`` says what the upload holds (``pair``:
one CSV with time, reference, device; ``single``: the device heading, CSV or NMEA;
``nmea``: the device's NMEA output) and ``max_files`` how many records one result takes
(card settling and friction: one per side). ``params`` are the plan item's parameters the
test needs.
"""

from __future__ import annotations

from dataclasses import dataclass

from django.db import models
from django.utils.translation import gettext_lazy as _

from analysis.typetests import presets

__all__ = ["KINDS", "Kind", "TestKind", "kind_of", "preset_choices"]


class TestKind(models.TextChoices):
    FOLLOW_UP = "follow_up", _("follow-up error")
    COURSE_CHANGE = "course_change", _("rapid course change")
    SETTLING = "settling", _("settling time and settle point")
    STATIC = "static", _("static error and deviation")
    DYNAMIC = "dynamic", _("dynamic peak amplitude")
    OUTPUT = "output", _("output: step, rate, alerts")
    SWIRL = "swirl", _("swirl error")
    CARD_SETTLING = "card_settling", _("card settling")
    FRICTION = "friction", _("friction error of the card")
    SPEED_ERROR = "speed_error", _("speed error correction")


@dataclass(frozen=True)
class Kind:
    """What one test reads and needs.

    Attributes
    ----------
    key : str
        A :class:`TestKind` value and the preset table's test name.
    files : {"pair", "single", "nmea"}
    max_files : int
    params : tuple of str
        Plan-item parameters the test uses (``rates_dps``, ``latitude_deg``,
        ``true_heading_deg``, ``field_ut``, ``power_cut_s``, ``limit_s``, ``speed_kn``,
        ``course_deg``, ``corrected``).
    required : tuple of str
        Those without which the test refuses.
    program : str
        The default description of the bench program (English; the plan item keeps its own).
    """

    key: str
    files: str
    max_files: int
    params: tuple[str, ...]
    required: tuple[str, ...]
    program: str


KINDS: dict[str, Kind] = {
    k.key: k
    for k in (
        Kind(
            "follow_up",
            "pair",
            1,
            ("rates_dps",),
            ("rates_dps",),
            "turntable ramps to plateaus of constant rate (e.g. 5, 10, 15, 20 °/s), 30 s each",
        ),
        Kind(
            "course_change",
            "pair",
            1,
            (),
            (),
            "a 180° turn at up to 20 °/s from rest, 60 s at rest before and after",
        ),
        Kind(
            "settling",
            "single",
            1,
            ("latitude_deg", "true_heading_deg"),
            ("latitude_deg",),
            "switch-on, level and stationary: a long static record (≥ 6 h plus 3 h 20 min)",
        ),
        Kind(
            "static",
            "pair",
            1,
            (),
            (),
            "static holds on N equidistant headings (e.g. 8 × 45°), ≥ 10 s at rest each",
        ),
        Kind(
            "dynamic",
            "pair",
            1,
            ("latitude_deg",),
            (),
            "the dynamic (sea-state) run of the bench, reference and device together",
        ),
        Kind(
            "output",
            "nmea",
            1,
            ("power_cut_s",),
            (),
            "the device's NMEA output logged for 10 min, the main power cut once",
        ),
        Kind(
            "swirl",
            "pair",
            1,
            ("field_ut",),
            ("field_ut",),
            "the bowl turned 180° at 6 °/s, 60 s at rest after",
        ),
        Kind(
            "card_settling",
            "single",
            2,
            ("limit_s",),
            (),
            "the card deflected 90° to each side, held and released; one record per side",
        ),
        Kind(
            "friction",
            "single",
            2,
            ("field_ut",),
            ("field_ut",),
            "the card at rest ≥ 5 s (its original position), deflected 90° to one side, held "
            "and released; then the same to the other side; one record per side",
        ),
        Kind(
            "speed_error",
            "pair",
            1,
            ("speed_kn", "course_deg", "latitude_deg", "corrected"),
            ("speed_kn", "course_deg", "latitude_deg"),
            "a steady course at the stated speed (e.g. 20 min at 20 kn on 000°), the true "
            "heading (GNSS/INS) and the gyro logged together",
        ),
    )
}


def kind_of(key: str) -> Kind:
    """The :class:`Kind` of a test (KeyError when the web layer does not plan it)."""
    return KINDS[key]


def preset_choices(test: str) -> list[tuple[str, str]]:
    """``(preset, "<preset> — <standard> <clause>")`` of a test's presets, the default first."""
    names = list(presets.preset_names(test))
    default = presets.default_preset(test)
    names.sort(key=lambda p: p != default)
    out = []
    for name in names:
        first = next(iter(presets.limits(test, name).values()))
        out.append((name, f"{name} — {first.standard} {first.clause}"))
    return out
