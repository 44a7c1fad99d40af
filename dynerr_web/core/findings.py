"""Wording of the analysis findings in the user's language.

``analysis.spectral`` returns each finding as ``{"code", "text", ...values}``; the English
``text`` is what the command line prints, the code and values are worded here with gettext so
the Russian interface does not show English sentences.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from django.utils.formats import number_format
from django.utils.translation import gettext as _
from django.utils.translation import pgettext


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
        "drift": _p(d.get("drift_pct")),
        "drift_hz": _n(d.get("drift_hz")),
        "motion": _p(d.get("motion_pct")),
        "lo": _n(d.get("motion_lo_hz")),
        "hi": _n(d.get("motion_hi_hz")),
        "noise": _p(d.get("noise_pct")),
        "noise_hz": _n(d.get("noise_hz")),
    }


def _band_dominant(d: dict) -> str:
    return _("%(band)s holds %(pct)s of the error variance (σ = %(bs)s° of %(s)s°).") % {
        "band": _band_name(d.get("band", "")),
        "pct": _p(d.get("pct")),
        "bs": _n(d.get("band_sigma_deg")),
        "s": _n(d.get("sigma_deg")),
    }


def _sigma_mismatch(d: dict) -> str:
    return _(
        "Spectral and time-domain σ disagree by %(pct)s (%(s)s° vs %(st)s°, %(method)s): "
        "the record may not be stationary."
    ) % {
        "pct": _p(d.get("pct")),
        "s": _n(d.get("sigma_deg")),
        "st": _n(d.get("sigma_time_deg")),
        "method": d.get("method", ""),
    }


def _unresolved_drift(d: dict) -> str:
    return _(
        "%(pct)s of the error variance lies below %(res)s Hz, the estimate's resolution "
        "(periods longer than %(period)s s): a drift slower than the analysis resolves, so σ "
        "depends on the record length and the record may not be stationary."
    ) % {
        "pct": _p(d.get("pct")),
        "res": _n(d.get("resolution_hz")),
        "period": _n(d.get("period_s"), 4),
    }


def _mean_dominates(d: dict) -> str:
    return _(
        "The mean (systematic) error %(mean)s° exceeds σ %(s)s°: RMS = %(rms)s° is dominated "
        "by it; check the zero alignment."
    ) % {"mean": _n(d.get("mean_deg")), "s": _n(d.get("sigma_deg")), "rms": _n(d.get("rms_deg"))}


def _user_band(d: dict) -> str:
    return _("σ in %(f1)s–%(f2)s Hz is %(bs)s° (%(pct)s of the error variance).") % {
        "f1": _n(d.get("f1_hz")),
        "f2": _n(d.get("f2_hz")),
        "bs": _n(d.get("band_sigma_deg")),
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
        "The device's resolution %(q)s° is not small against σ = %(s)s°: σ is the error as "
        "read and holds its quantisation error (q²/12 where the motion sweeps the steps); "
        "where the motion dwells within a step that error follows the motion and the "
        "interval of σ may be too narrow."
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
        "reference_noise": _("reference's stated white noise"),
    }.get(key, key)


def distribution_label(name: str) -> str:
    """The name of a budget row's distribution."""
    return {
        "t": _("Student's t"),
        "normal": _("normal"),
        "rectangular": _("rectangular"),
        "triangular": _("triangular"),
        "one-sided rectangular": _("one-sided rectangular"),
        "stated": _("stated (with its degrees of freedom)"),
        "in σ as read": _("in σ as read (no correction)"),
    }.get(name, name)


def budget_findings(budget: dict | None) -> list[str]:
    """The findings of an uncertainty budget (``budget["findings"]``) in the active language."""
    return finding_texts({"finding_details": list((budget or {}).get("findings") or [])})


def _interval_unreliable(d: dict) -> str:
    return _(
        "The 95 %% interval of σ (ν = %(dof)s) may not hold the true σ: %(pct)s of the error "
        "variance is at periods longer than %(period)s s (half the record), yet the error's "
        "correlation as this record shows it lasts only %(tau)s s: the record holds too little "
        "of the drift for ν to count it, so σ and its interval may be low. Record longer, or "
        "find the drift's cause."
    ) % {
        "dof": _n(d.get("dof_sigma")),
        "pct": _p(d.get("pct")),
        "period": _n(d.get("period_s"), 4),
        "tau": _n(d.get("tau_s")),
    }


def _interval_widened(d: dict) -> str:
    return _(
        "The 95 %% interval of σ was extended to %(lo)s–%(hi)s° so that it holds the "
        "time-domain σ %(st)s° as well: Welch's per-segment centring loses the error that "
        "varies slower than a segment."
    ) % {
        "lo": _n(d.get("ci_lo_deg")),
        "hi": _n(d.get("ci_hi_deg")),
        "st": _n(d.get("sigma_time_deg")),
    }


def _motion_band_widened(d: dict) -> str:
    return _(
        "The given motion band %(glo)s–%(ghi)s Hz was widened to %(lo)s–%(hi)s Hz (2.5 × the "
        "%(res)s Hz resolution each side) so that the estimate's leakage from the motion is "
        "not counted as drift or noise."
    ) % {
        "glo": _n(d.get("given_lo_hz"), 4),
        "ghi": _n(d.get("given_hi_hz"), 4),
        "lo": _n(d.get("lo_hz"), 4),
        "hi": _n(d.get("hi_hz"), 4),
        "res": _n(d.get("resolution_hz")),
    }


def _mean_interval_widened(d: dict) -> str:
    return _(
        "%(pct)s of the error variance is at periods longer than half the record: the record "
        "does not resolve the drift that moves its mean, so the mean's uncertainty is widened "
        "%(f)s× (u = %(u)s°); a longer record states it better."
    ) % {"pct": _p(d.get("slow_share_pct")), "f": _n(d.get("factor")), "u": _n(d.get("mean_u_deg"))}


def _reference_noise_corrected(d: dict) -> str:
    return _(
        "The reference's stated white reading noise s = %(s)s° is removed from σ: "
        "σ = √(σ̂² − s²) = %(sc)s°, with the uncertainty of s in the budget."
    ) % {"s": _n(d.get("ref_noise_deg")), "sc": _n(d.get("sigma_corrected_deg"), 4)}


def _motion_repeats(d: dict) -> str:
    return _(
        "The reference repeats every %(p)s s (%(k)s times in the record): an error that follows "
        "the motion (the device's quantisation, a nonlinearity) repeats with it, so the record "
        "holds fewer independent states of it than samples. The interval of σ takes "
        "ν = %(used)s from the squared error's correlation at the repeat lags (%(before)s "
        "without them; %(pct)s of the variance of σ̂² is there). A program as long as the "
        "record avoids it."
    ) % {
        "p": _n(d.get("period_s"), 4),
        "k": _n(d.get("repeats")),
        "used": _n(d.get("dof_used"), 4),
        "before": _n(d.get("dof_before"), 4),
        "pct": _p(d.get("repeat_share_pct")),
    }


def _drift_band_unresolved(d: dict) -> str:
    return _(
        "%(pct)s of the error variance (%(band)s of the drift band's) is at periods longer "
        "than half the record: the record holds about one cycle of the drift, so the drift "
        "band's 95 %% interval counts one Fourier cell (ν = %(used)s; %(corr)s from its "
        "correlation function): %(lo)s–%(hi)s°. A drift that stayed nearly constant over the "
        "record is in the mean error instead; a longer record states the drift better."
    ) % {
        "pct": _p(d.get("slow_share_pct")),
        "band": _p(d.get("band_slow_pct")),
        "used": _n(d.get("dof_used")),
        "corr": _n(d.get("dof_correlation")),
        "lo": _n(d.get("ci_lo_deg")),
        "hi": _n(d.get("ci_hi_deg")),
    }


_WORDING: dict[str, Callable[[dict], str]] = {
    "motion_repeats": _motion_repeats,
    "drift_band_unresolved": _drift_band_unresolved,
    "mean_interval_widened": _mean_interval_widened,
    "reference_noise_corrected": _reference_noise_corrected,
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
    "interval_unreliable": _interval_unreliable,
    "interval_widened": _interval_widened,
    "motion_band_widened": _motion_band_widened,
}


# ---- time base, holes, instants, headings (analysis.prepare: Pair.findings) -----------------


def _role(code: str) -> str:
    return {"device": _("device"), "reference": _("reference")}.get(code, code)


def _rezeroed(d: dict) -> str:
    return _(
        "Both logs were re-zeroed at their first samples as asked (each clock taken to start "
        "with its own log); as written, the device log started %(dt)s s after the reference "
        "log."
    ) % {"dt": _n(d.get("start_diff_s"), 4)}


def _latency_start_share(d: dict) -> str:
    return _(
        "The estimated latency %(lat)s s is %(pct)s of the %(dt)s s between the first samples "
        "of the two logs: their relative clocks may not be one clock (or not start together); "
        "check how the logs were started."
    ) % {
        "lat": _n(d.get("latency_s")),
        "pct": _p(d.get("share_pct")),
        "dt": _n(d.get("start_diff_s"), 4),
    }


def _gap_split(d: dict) -> str:
    return _(
        "%(n)s hole(s) in time (the longest %(hole)s s, in %(source)s) split the overlap "
        "into %(parts)s part(s); the longest part, %(a)s–%(b)s s (%(kept)s s of %(total)s s), "
        "was evaluated."
    ) % {
        "n": d.get("n_holes"),
        "hole": _n(d.get("longest_hole_s"), 4),
        "source": d.get("source", ""),
        "parts": d.get("n_parts"),
        "a": _n(d.get("kept_start_s"), 6),
        "b": _n(d.get("kept_end_s"), 6),
        "kept": _n(d.get("kept_s"), 4),
        "total": _n(d.get("overlap_s"), 4),
    }


def _resampled_median_rate(d: dict) -> str:
    step = d.get("median_step_s")
    return _(
        "The %(clock)s clock is irregular (steps %(lo)s–%(hi)s s, median %(h)s s): the error "
        "was taken at its own instants and put on a uniform %(fs)s Hz grid, each grid point "
        "taking the nearest sample (%(filled)s points filled, %(dropped)s samples left out); "
        "σ at the own instants %(s_own)s°, on the grid %(s_grid)s° (%(moved)s %%)."
    ) % {
        "clock": _role(d.get("clock", "")),
        "lo": _n(d.get("min_step_s")),
        "hi": _n(d.get("max_step_s")),
        "h": _n(step),
        "fs": _n(1.0 / step if step else None, 4),
        "filled": d.get("n_filled"),
        "dropped": d.get("n_dropped"),
        "s_own": _n(d.get("sigma_own_deg"), 4),
        "s_grid": _n(d.get("sigma_grid_deg"), 4),
        "moved": _n(d.get("sigma_change_pct"), 2),
    }


def _interpolated_across_missing(d: dict) -> str:
    return _(
        "%(source)s has %(n)s step(s) longer than 1.5 median steps (up to %(max)s s, median "
        "%(h)s s) inside the overlap: it was interpolated across them."
    ) % {
        "source": d.get("source", ""),
        "n": d.get("n_steps"),
        "max": _n(d.get("max_step_s")),
        "h": _n(d.get("median_step_s")),
    }


def _device_interpolated(d: dict) -> str:
    change = d.get("white_noise_change_pct")
    return _(
        "The device (%(fd)s Hz) was interpolated linearly at the %(fc)s Hz reference instants "
        "(the sparser clock): an uncorrelated device noise would show %(pct)s lower in σ (the "
        "motion and slow errors are kept)."
    ) % {
        "fd": _n(d.get("device_fs_hz"), 4),
        "fc": _n(d.get("clock_fs_hz"), 4),
        "pct": _p(None if change is None else -float(change)),
    }


def _low_device_rate(d: dict) -> str:
    fs = d.get("device_fs_hz")
    hi = d.get("motion_hi_hz")
    return _(
        "The device samples at %(fs)s Hz, %(k)s samples per period of the highest motion "
        "frequency %(hi)s Hz (99 %% of the reference's variance lies below it): dynamic "
        "errors above %(nyq)s Hz alias into the error and the latency resolves coarsely; at "
        "least %(need)s Hz is expected."
    ) % {
        "fs": _n(fs, 4),
        "k": _n(d.get("samples_per_period")),
        "hi": _n(hi),
        "nyq": _n(None if fs is None else fs / 2),
        "need": _n(None if hi is None else 6 * hi),
    }


def _heading_detected(d: dict) -> str:
    names = ", ".join(d.get("names") or [])
    if d.get("quantity"):
        why = _("the device channel is %(q)s") % {"q": d["quantity"]}
        if names:
            why += ", " + _("read from %(names)s") % {"names": names}
    else:
        why = _("channels named %(names)s") % {"names": names}
    return _("Evaluated as a heading (%(why)s): the error was wrapped into (−180°, 180°].") % {
        "why": why
    }


def _heading_steps_on_clock(d: dict) -> str:
    return _(
        "The heading of %(source)s changes by up to %(step)s° between successive samples; it "
        "was compared at its own instants (the other log interpolated there), never "
        "interpolated itself."
    ) % {"source": d.get("source", ""), "step": _n(d.get("max_step_deg"), 4)}


def _shorter_than_program(d: dict) -> str:
    duration, program_s = d.get("duration_s"), d.get("program_s")
    share = 100.0 * float(duration) / float(program_s) if duration and program_s else None
    return _(
        "The record is %(t)s s long but program %(p)s runs %(pt)s s: only %(pct)s of the "
        "program was recorded. Check that the whole log was chosen; a short record may fail "
        "the certificate's record-length condition."
    ) % {"t": _n(duration, 4), "p": d.get("program", ""), "pt": _n(program_s, 4), "pct": _p(share)}


_WORDING.update(
    {
        "shorter_than_program": _shorter_than_program,
        "rezeroed": _rezeroed,
        "latency_start_share": _latency_start_share,
        "gap_split": _gap_split,
        "resampled_median_rate": _resampled_median_rate,
        "interpolated_across_missing": _interpolated_across_missing,
        "device_interpolated": _device_interpolated,
        "low_device_rate": _low_device_rate,
        "heading_detected": _heading_detected,
        "heading_steps_on_clock": _heading_steps_on_clock,
    }
)


def _clock_drift(d: dict) -> str:
    return _(
        "The device clock drifts against the reference by %(ppm)s ppm (± %(se)s ppm, from the "
        "latency in %(n)s windows of %(w)s s: %(l0)s ms at the start, %(l1)s ms at the end). "
        "The device was re-timed by the fitted clock (t' = t − ρ·(t − t_start): the clocks "
        "taken as set when the recording started) before the error was formed; uncorrected, "
        "the changing delay would add ẋ·δt to the error."
    ) % {
        "ppm": _n(d.get("drift_ppm")),
        "se": _n(d.get("se_ppm"), 2),
        "n": d.get("n_windows"),
        "w": _n(d.get("window_s")),
        "l0": _n(d.get("latency_start_ms"), 4),
        "l1": _n(d.get("latency_end_ms"), 4),
    }


def _error_constant(d: dict) -> str:
    return _(
        "The error is constant (%(mean)s° at every sample): the device equals the reference "
        "plus an offset. σ = 0 exactly; its interval is [0, 0] and no band split applies."
    ) % {"mean": _n(d.get("mean_deg"), 6)}


def _device_constant(d: dict) -> str:
    return _(
        "The device output does not change over the whole record while the reference moves: "
        "σ is the motion itself. Check the device's connection and the column or sentence "
        "chosen."
    )


def _non_gaussian(d: dict) -> str:
    parts = []
    reasons = d.get("reasons") or []
    if "clipping" in reasons:
        parts.append(
            _("%(n)s samples held at the device's extreme (clipping)") % {"n": d.get("n_clipped")}
        )
    if "spikes" in reasons:
        shown = d.get("spike_times_s") or []
        times = pgettext("separator of a list of times", ", ").join(_n(t, 4) for t in shown)
        if (d.get("n_spikes") or 0) > len(shown):
            times += pgettext("separator of a list of times", ", ") + "…"
        parts.append(
            _("%(n)s spikes beyond 6 robust σ (up to %(z)s σ; at %(t)s s)")
            % {"n": d.get("n_spikes"), "z": _n(d.get("max_z"), 3), "t": times}
        )
    if "kurtosis" in reasons:
        parts.append(
            _("excess kurtosis %(k)s (± %(se)s for a Gaussian error)")
            % {"k": _n(d.get("excess_kurtosis"), 3), "se": _n(d.get("kurtosis_se"), 2)}
        )
    return _(
        "The error is not Gaussian: %(what)s. The interval of σ takes ν from the error's fourth "
        "moment (%(used)s; %(gauss)s if it were Gaussian)."
    ) % {
        "what": "; ".join(parts),
        "used": _n(d.get("dof_used"), 4),
        "gauss": _n(d.get("dof_gaussian"), 4),
    }


_WORDING.update(
    {
        "clock_drift": _clock_drift,
        "error_constant": _error_constant,
        "device_constant": _device_constant,
        "non_gaussian": _non_gaussian,
    }
)


def finding_text(d: dict) -> str:
    """One finding dict worded in the active language (its English ``text`` as fallback)."""
    word = _WORDING.get(d.get("code", ""))  # no code: no wording ("" is no key)
    try:
        return word(d) if word else str(d.get("text", ""))
    except (TypeError, ValueError, KeyError):
        return str(d.get("text", ""))


def finding_texts(findings: Iterable = (), details: Iterable | None = None) -> list[str]:
    """Each finding worded in the active language (English text as fallback).

    ``details`` are the findings as codes with values (an analysis summary's
    ``finding_details``); without them (a result stored before the codes existed) the
    English sentences ``findings`` are given as they are.
    """
    details = list(details or ())
    if not details:
        return [str(x) for x in findings or ()]
    out = []
    for d in details:
        word = _WORDING.get(d.get("code", ""))  # no code: no wording ("" is no key)
        try:
            out.append(word(d) if word else str(d.get("text", "")))
        except (TypeError, ValueError, KeyError):
            out.append(str(d.get("text", "")))
    return out
