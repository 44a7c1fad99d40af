"""Wording of the analysis findings in the user's language.

``analysis.spectral`` returns each finding as ``{"code", "text", ...values}``; the English
``text`` is what the command line prints, the code and values are worded here with gettext so
the Russian interface does not show English sentences.
"""

from __future__ import annotations

from collections.abc import Callable

from django.utils.formats import number_format
from django.utils.translation import gettext as _


def _n(value, digits: int = 3) -> str:
    if value is None:
        return "—"
    v = float(value)
    if v == 0:
        return "0"
    text = f"{v:.{digits}g}"
    if "e" in text:
        return text
    decimals = len(text.split(".")[1]) if "." in text else 0
    return number_format(round(v, decimals), decimal_pos=decimals)


def _p(value) -> str:
    return "—" if value is None else number_format(round(float(value)), decimal_pos=0) + " %"


def _band_name(code: str) -> str:
    return {
        "drift": _("Low-frequency drift"),
        "motion": _("The motion band"),
        "noise": _("High-frequency noise"),
    }.get(code, code)


def _band_split(d: dict) -> str:
    return _(
        "Error variance split: %(drift)s low-frequency drift (below %(drift_hz)s Hz), "
        "%(motion)s motion band (%(lo)s–%(hi)s Hz), %(noise)s high-frequency noise "
        "(above %(noise_hz)s Hz)."
    ) % {
        "drift": _p(d.get("drift_pct")), "drift_hz": _n(d.get("drift_hz")),
        "motion": _p(d.get("motion_pct")), "lo": _n(d.get("motion_lo_hz")),
        "hi": _n(d.get("motion_hi_hz")), "noise": _p(d.get("noise_pct")),
        "noise_hz": _n(d.get("noise_hz")),
    }


def _band_dominant(d: dict) -> str:
    return _("%(band)s holds %(pct)s of the error variance (σ = %(bs)s° of %(s)s°).") % {
        "band": _band_name(d.get("band", "")), "pct": _p(d.get("pct")),
        "bs": _n(d.get("band_sigma_deg")), "s": _n(d.get("sigma_deg")),
    }


def _sigma_mismatch(d: dict) -> str:
    return _(
        "Spectral and time-domain σ disagree by %(pct)s (%(s)s° vs %(st)s°, %(method)s): "
        "the record may not be stationary."
    ) % {"pct": _p(d.get("pct")), "s": _n(d.get("sigma_deg")),
         "st": _n(d.get("sigma_time_deg")), "method": d.get("method", "")}


def _unresolved_drift(d: dict) -> str:
    return _(
        "%(pct)s of the error variance lies below %(res)s Hz, the estimate's resolution "
        "(periods longer than %(period)s s): a drift slower than the analysis resolves, so σ "
        "depends on the record length and the record may not be stationary."
    ) % {"pct": _p(d.get("pct")), "res": _n(d.get("resolution_hz")),
         "period": _n(d.get("period_s"), 4)}


def _mean_dominates(d: dict) -> str:
    return _(
        "The mean (systematic) error %(mean)s° exceeds σ %(s)s°: RMS = %(rms)s° is dominated "
        "by it; check the zero alignment."
    ) % {"mean": _n(d.get("mean_deg")), "s": _n(d.get("sigma_deg")), "rms": _n(d.get("rms_deg"))}


def _user_band(d: dict) -> str:
    return _("σ in %(f1)s–%(f2)s Hz is %(bs)s° (%(pct)s of the error variance).") % {
        "f1": _n(d.get("f1_hz")), "f2": _n(d.get("f2_hz")), "bs": _n(d.get("band_sigma_deg")),
        "pct": _p(d.get("pct")),
    }


def _budget_shift(d: dict) -> str:
    shift = float(d.get("shift_deg") or 0.0)
    if shift < 0:
        return _(
            "σ is reported as measured, but the reference's random error and the device's "
            "resolution make it too large: the budget puts the true σ %(s)s° below it on "
            "average, and its interval is moved by that much."
        ) % {"s": _n(abs(shift))}
    return _(
        "σ is reported as measured, but the reference's scale or time error can hide part of "
        "the device's error: the budget puts the true σ %(s)s° above it on average, and its "
        "interval is moved by that much."
    ) % {"s": _n(abs(shift))}


def _budget_non_normal(d: dict) -> str:
    return _(
        "A contribution that is not normal dominates the budget: the coverage factor "
        "k = %(k)s comes from the convolved distributions of the contributions, not from "
        "Student's t (%(kt)s)."
    ) % {"k": _n(d.get("k")), "kt": _n(d.get("k_t"))}


def _resolution_coarse(d: dict) -> str:
    return _(
        "The device's resolution %(q)s° is not small against σ = %(s)s°: its quantisation "
        "error is not a noise independent of the motion and the budget's resolution row is "
        "only indicative."
    ) % {"q": _n(d.get("resolution_deg")), "s": _n(d.get("sigma_deg"))}


def _budget_type_b_dominates(d: dict) -> str:
    return _(
        "The bench reference's contributions outweigh the sampling of σ: u_c = %(uc)s° "
        "against %(ua)s° from the record alone, so a longer record will not make "
        "U = %(U)s° much smaller."
    ) % {"uc": _n(d.get("u_c_deg")), "ua": _n(d.get("u_type_a_deg")), "U": _n(d.get("U_deg"))}


def _budget_no_reference_data(d: dict) -> str:
    return _(
        "Bench %(bench)s does not state its reference's uncertainty, scale error and "
        "synchronisation uncertainty: no uncertainty budget; the expanded uncertainty is the "
        "sampling term alone."
    ) % {"bench": d.get("bench", "")}


def _budget_failed(d: dict) -> str:
    return _("No uncertainty budget: %(m)s") % {"m": d.get("message", "")}


def budget_row_label(key: str) -> str:
    """The name of an uncertainty budget row (``analysis.uncertainty.BudgetRow.key``)."""
    return {
        "sampling": _("sampling of σ (finite record)"),
        "reference": _("reference's random error"),
        "scale": _("reference's scale error"),
        "timing": _("time offset between reference and device"),
        "resolution": _("device resolution"),
    }.get(key, key)


def distribution_label(name: str) -> str:
    """The name of a budget row's distribution."""
    return {
        "t": _("Student's t"),
        "normal": _("normal"),
        "rectangular": _("rectangular"),
        "triangular": _("triangular"),
        "one-sided rectangular": _("one-sided rectangular"),
    }.get(name, name)


def budget_findings(budget: dict | None) -> list[str]:
    """The findings of an uncertainty budget (``budget["findings"]``) in the active language."""
    return finding_texts({"finding_details": list((budget or {}).get("findings") or [])})


_WORDING: dict[str, Callable[[dict], str]] = {
    "band_split": _band_split,
    "band_dominant": _band_dominant,
    "sigma_mismatch": _sigma_mismatch,
    "unresolved_drift": _unresolved_drift,
    "mean_dominates": _mean_dominates,
    "user_band": _user_band,
    "budget_shift": _budget_shift,
    "budget_non_normal": _budget_non_normal,
    "resolution_coarse": _resolution_coarse,
    "budget_type_b_dominates": _budget_type_b_dominates,
    "budget_no_reference_data": _budget_no_reference_data,
    "budget_failed": _budget_failed,
}


def finding_texts(summary: dict) -> list[str]:
    """Each finding of ``summary`` worded in the active language (English text as fallback)."""
    details = summary.get("finding_details")
    if not details:
        return [str(x) for x in summary.get("findings") or []]
    out = []
    for d in details:
        word = _WORDING.get(d.get("code"))
        try:
            out.append(word(d) if word else str(d.get("text", "")))
        except (TypeError, ValueError, KeyError):
            out.append(str(d.get("text", "")))
    return out
