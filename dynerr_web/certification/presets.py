"""Tolerance presets: the dynamic-error limits of the standards, each with its source clause.

The standards state the dynamic error as an *amplitude* (``±1.5°``); the spectral method gives
σ. A preset therefore applies its limit ``L`` to ``k·σ`` and says how ``k`` was chosen:

* ``error_model="gaussian"`` (default), ``k = 2``: the limit is read as the 95 % bound of a
  Gaussian error, ``P(|ε| ≤ 2σ) = 95.4 %``. The bench motion is pseudo-random and
  polyharmonic (many components with independent phases), so the device error is close to
  Gaussian; read as a sine amplitude instead, the limit would be exceeded 15.7 % of the time
  (``P(|ε| > √2·σ)`` for a Gaussian error). ISO 22090-2 states its static limit the same way
  ("±1.0° (95 %)").
* ``error_model="sinusoidal"``, ``k = √2``: the error is one sine and the limit is its amplitude,
  ``A = √2·σ``. Appropriate only when the error is dominated by one harmonic.

The chosen ``k`` and the sentence explaining it are stored on the tolerance and printed on
the certificate.

Sources (clause wording checked against the published texts; quoted limits only):

* IMO MSC.116(73), annex §4.3.2.3 (transmitting heading devices): "The dynamic error amplitude
  should be less than ±1.5°. The dynamic error frequency should be less than 0.033 Hz …
  if the amplitude of the dynamic error exceeds ±0.5°" — an overall limit of 1.5° and 0.5° for
  the error above 0.033 Hz (period shorter than 30 s).
* ISO 22090-1:2002 §5.3.2 (gyro-compasses as THDs): the same, with the overall amplitude
  limit ``±1.5°·sec φ`` at latitude φ.
* IMO MSC.363(92), annex, accuracy (electronic inclinometers): "5 per cent of reading or ±1°,
  whichever is the greater" for angle measurements. The "reading" of a random roll is taken
  as the motion's amplitude ``k·σ_x`` of the tolerance's sea-state profile, so
  ``L = max(1°, 0.05·k·σ_x)``.
* IMO A.382(X), annex (magnetic compasses) gives the directional (static) error and no
  dynamic limit; for a magnetic sensing part of a THD, MSC.116(73) (footnote to §4.3) requires
  A.382(X) and its §4.3.2.3 sets the dynamic error amplitude ``< ±1.5°``, which is used here.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from django.utils.translation import get_language
from django.utils.translation import gettext as _

from dynerr_web.core.findings import _n

__all__ = [
    "ERROR_MODELS",
    "TOLERANCE_PRESETS",
    "Preset",
    "comparison_note_text",
    "preset_values",
]

#: How an amplitude limit is compared with σ: error model → (k, explanation).
ERROR_MODELS: dict[str, tuple[float, str]] = {
    "gaussian": (
        2.0,
        "The standard states an amplitude; the limit is applied to 2·σ, the 95 % bound of a "
        "Gaussian error (P(|ε| ≤ 2σ) = 95.4 %), since the polyharmonic bench motion makes "
        "the error close to Gaussian.",
    ),
    "sinusoidal": (
        math.sqrt(2.0),
        "The standard states an amplitude; the limit is applied to √2·σ, the amplitude of a "
        "sinusoidal error of standard deviation σ.",
    ),
    "sigma": (1.0, "The limit is stated on σ itself (k = 1)."),
}


@dataclass(frozen=True)
class Preset:
    """One standard's dynamic-error limit.

    Attributes
    ----------
    key : str
        Stored in ``Tolerance.preset``.
    name : str
        Short title.
    source_clause : str
        Standard, clause and the limit as stated.
    amplitude_deg : float
        Overall limit ``L``, deg (applied to ``k·σ``).
    device_kinds : tuple of str
        ``DeviceType.kind`` values the preset is meant for.
    band_hz : tuple of (float, float or None) or None
        Band of the second limit, Hz; None as upper edge means the Nyquist frequency.
    band_amplitude_deg : float or None
        Limit on ``k·σ`` in that band, deg.
    latitude_secant : bool
        The overall limit is multiplied by ``sec φ`` (gyro-compasses).
    relative_to_reading : float or None
        The limit is ``max(amplitude_deg, fraction·k·σ_motion)`` (inclinometers).
    """

    key: str
    name: str
    source_clause: str
    amplitude_deg: float
    device_kinds: tuple[str, ...]
    band_hz: tuple[float, float | None] | None = None
    band_amplitude_deg: float | None = None
    latitude_secant: bool = False
    relative_to_reading: float | None = None


TOLERANCE_PRESETS: dict[str, Preset] = {
    p.key: p
    for p in (
        Preset(
            key="imo-msc116-thd",
            name="IMO MSC.116(73) transmitting heading device, dynamic error",
            source_clause=(
                "IMO MSC.116(73), annex §4.3.2.3: dynamic error amplitude < ±1.5°; "
                "above 0.033 Hz (period < 30 s) the amplitude shall not exceed ±0.5°"
            ),
            amplitude_deg=1.5,
            band_hz=(0.033, None),
            band_amplitude_deg=0.5,
            device_kinds=("gyrocompass", "magnetic_compass", "attitude_sensor", "other"),
        ),
        Preset(
            key="iso-22090-1-gyro",
            name="ISO 22090-1 gyro-compass (THD), dynamic error",
            source_clause=(
                "ISO 22090-1:2002 §5.3.2: dynamic error amplitude < ±1.5°·sec φ; "
                "above 0.033 Hz (period < 30 s) the amplitude shall not exceed ±0.5°"
            ),
            amplitude_deg=1.5,
            band_hz=(0.033, None),
            band_amplitude_deg=0.5,
            latitude_secant=True,
            device_kinds=("gyrocompass",),
        ),
        Preset(
            key="imo-msc363-inclinometer",
            name="IMO MSC.363(92) electronic inclinometer, angle accuracy",
            source_clause=(
                "IMO MSC.363(92), annex, accuracy: 5 % of reading or ±1°, whichever is the "
                "greater (angle measurements)"
            ),
            amplitude_deg=1.0,
            relative_to_reading=0.05,
            device_kinds=("inclinometer", "attitude_sensor"),
        ),
        Preset(
            key="imo-a382-magnetic",
            name="IMO A.382(X) magnetic compass, dynamic error",
            source_clause=(
                "IMO A.382(X) annex (no dynamic limit of its own) with MSC.116(73) §4.3.2.3 "
                "for a magnetic sensing part: dynamic error amplitude < ±1.5°"
            ),
            amplitude_deg=1.5,
            device_kinds=("magnetic_compass",),
        ),
    )
}


def preset_values(
    key: str,
    *,
    error_model: str = "gaussian",
    latitude_deg: float | None = None,
    motion_sigma_deg: float | None = None,
) -> dict:
    """Field values of a :class:`~dynerr_web.certification.models.Tolerance` from a preset.

    Parameters
    ----------
    key : str
        A key of :data:`TOLERANCE_PRESETS`.
    error_model : {"gaussian", "sinusoidal"}
        How the amplitude limit is compared with σ (module docstring).
    latitude_deg : float, optional
        Latitude φ of the test, deg, for presets with a ``sec φ`` limit (required there,
        |φ| ≤ 70° as the standards' operating range).
    motion_sigma_deg : float, optional
        σ of the profile's motion, deg, for limits relative to the reading (required there).

    Returns
    -------
    dict
        ``preset``, ``source_clause``, ``sigma_limit_deg`` (L on k·σ), ``sigma_factor`` (k),
        ``comparison_note``, ``band_lo_hz``, ``band_hi_hz``, ``band_sigma_limit_deg``.

    Raises
    ------
    ValueError
        Unknown preset or error model, or a missing / out-of-range parameter.
    """
    if key not in TOLERANCE_PRESETS:
        raise ValueError(
            f"unknown tolerance preset {key!r} (expected one of {', '.join(TOLERANCE_PRESETS)})"
        )
    if error_model not in ("gaussian", "sinusoidal"):
        raise ValueError(f"error model must be 'gaussian' or 'sinusoidal', not {error_model!r}")
    p = TOLERANCE_PRESETS[key]
    k, note = ERROR_MODELS[error_model]
    limit = p.amplitude_deg
    extra = ""
    if p.latitude_secant:
        if latitude_deg is None or not math.isfinite(latitude_deg) or abs(latitude_deg) > 70:
            raise ValueError(
                f"preset {key} needs the test latitude φ, |φ| ≤ 70°, got {latitude_deg!r}"
            )
        limit = p.amplitude_deg / math.cos(math.radians(latitude_deg))
        extra = f" At φ = {latitude_deg:g}°: L = {p.amplitude_deg:g}°·sec φ = {limit:.3f}°."
    if p.relative_to_reading is not None:
        if motion_sigma_deg is None or not (motion_sigma_deg > 0):
            raise ValueError(
                f"preset {key} needs the σ of the profile's motion, got {motion_sigma_deg!r}"
            )
        reading = k * motion_sigma_deg
        limit = max(p.amplitude_deg, p.relative_to_reading * reading)
        extra = (
            f" Reading = k·σ of the profile's motion = {reading:.3g}°: "
            f"L = max({p.amplitude_deg:g}°, {100 * p.relative_to_reading:g} % · "
            f"{reading:.3g}°) = {limit:.3g}°."
        )
    return {
        "preset": p.key,
        "source_clause": p.source_clause,
        "sigma_limit_deg": float(limit),
        "sigma_factor": float(k),
        "comparison_note": (note + extra)[:300],
        "band_lo_hz": None if p.band_hz is None else float(p.band_hz[0]),
        "band_hi_hz": None if p.band_hz is None or p.band_hz[1] is None else float(p.band_hz[1]),
        "band_sigma_limit_deg": None
        if p.band_amplitude_deg is None
        else float(p.band_amplitude_deg),
    }


_AT_LATITUDE = re.compile(
    r" At φ = (?P<phi>[0-9.eE+\-]+)°: L = (?P<l0>[0-9.eE+\-]+)°·sec φ = (?P<l>[0-9.eE+\-]+)°\."
)
_READING = re.compile(
    r" Reading = k·σ of the profile's motion = (?P<r>[0-9.eE+\-]+)°: L = max\("
    r"(?P<l0>[0-9.eE+\-]+)°, (?P<pct>[0-9.eE+\-]+) % · [0-9.eE+\-]+°\) = (?P<l>[0-9.eE+\-]+)°\."
)


def comparison_note_text(note: str | None) -> str:
    """A preset's comparison note (English, as :func:`preset_values` stores it) in the active
    language; a note typed by a person, or one not recognised, as written."""
    text = str(note or "")
    if (get_language() or "en").split("-")[0] == "en":
        return text
    worded = {
        ERROR_MODELS["gaussian"][1]: _(
            "The standard states an amplitude; the limit is applied to 2·σ, the 95 % bound "
            "of a Gaussian error (P(|ε| ≤ 2σ) = 95.4 %), since the polyharmonic bench motion "
            "makes the error close to Gaussian."
        ),
        ERROR_MODELS["sinusoidal"][1]: _(
            "The standard states an amplitude; the limit is applied to √2·σ, the amplitude of "
            "a sinusoidal error of standard deviation σ."
        ),
        ERROR_MODELS["sigma"][1]: _("The limit is stated on σ itself (k = 1)."),
    }
    head = next((n for n in worded if text.startswith(n)), None)
    if head is None:
        return text
    rest, out = text[len(head) :], str(worded[head])
    m = _AT_LATITUDE.fullmatch(rest)
    if m:
        return (
            out
            + " "
            + _("At φ = %(phi)s°: L = %(l0)s°·sec φ = %(l)s°.")
            % {
                "phi": _n(float(m["phi"]), 4),
                "l0": _n(float(m["l0"]), 4),
                "l": _n(float(m["l"]), 4),
            }
        )
    m = _READING.fullmatch(rest)
    if m:
        return (
            out
            + " "
            + _(
                "Reading = k·σ of the profile's motion = %(r)s°: L = max(%(l0)s°, %(pct)s %% of "
                "the reading) = %(l)s°."
            )
            % {
                "r": _n(float(m["r"]), 3),
                "l0": _n(float(m["l0"]), 3),
                "pct": _n(float(m["pct"]), 3),
                "l": _n(float(m["l"]), 3),
            }
        )
    return out if not rest else out + rest
