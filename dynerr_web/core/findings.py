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


def _interval_unreliable(d: dict) -> str:
    return _(
        "The 95 %% interval of σ (ν = %(dof)s) may not hold the true σ: %(pct)s of the error "
        "variance is at periods longer than %(period)s s (half the record), a drift the record "
        "hardly resolves; centring the record removes part of it, so σ and its interval may be "
        "low. Record longer, or find the drift's cause."
    ) % {"dof": _n(d.get("dof_sigma")), "pct": _p(d.get("pct")),
         "period": _n(d.get("period_s"), 4)}


def _interval_widened(d: dict) -> str:
    return _(
        "The 95 %% interval of σ was extended to %(lo)s–%(hi)s° so that it holds the "
        "time-domain σ %(st)s° as well: Welch's per-segment centring loses the error that "
        "varies slower than a segment."
    ) % {"lo": _n(d.get("ci_lo_deg")), "hi": _n(d.get("ci_hi_deg")),
         "st": _n(d.get("sigma_time_deg"))}


def _motion_band_widened(d: dict) -> str:
    return _(
        "The given motion band %(glo)s–%(ghi)s Hz was widened to %(lo)s–%(hi)s Hz (2.5 × the "
        "%(res)s Hz resolution each side) so that the estimate's leakage from the motion is "
        "not counted as drift or noise."
    ) % {"glo": _n(d.get("given_lo_hz"), 4), "ghi": _n(d.get("given_hi_hz"), 4),
         "lo": _n(d.get("lo_hz"), 4), "hi": _n(d.get("hi_hz"), 4),
         "res": _n(d.get("resolution_hz"))}


_WORDING: dict[str, Callable[[dict], str]] = {
    "band_split": _band_split,
    "band_dominant": _band_dominant,
    "sigma_mismatch": _sigma_mismatch,
    "unresolved_drift": _unresolved_drift,
    "mean_dominates": _mean_dominates,
    "user_band": _user_band,
    "interval_unreliable": _interval_unreliable,
    "interval_widened": _interval_widened,
    "motion_band_widened": _motion_band_widened,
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
