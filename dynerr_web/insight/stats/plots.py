"""JSON-safe data for the statistics pages' plotly figures (drawn by static/js/stats.js).

Computing lives in :mod:`dynerr_web.insight.stats.selectors`; this module only reshapes its results
into arrays and translated axis titles, embedded in the page with ``json_script``.
"""

from __future__ import annotations

from typing import Any

from django.utils.translation import get_language, pgettext
from django.utils.translation import gettext as _

from dynerr_web.core.templatetags.dynerr_ui import sig

from .selectors import BatchDetail, Dashboard, DeviceHistory, GroupStats

__all__ = [
    "batch_plot_data",
    "dashboard_plot_data",
    "device_plot_data",
    "limit_texts",
    "separators",
]


def separators() -> str:
    """plotly's ``separators`` (decimal mark, then thousands mark) of the active language:
    the decimal comma and a space in Russian, the point and a comma otherwise."""
    return ", " if (get_language() or "").split("-")[0] == "ru" else ".,"


def limit_texts(
    limit_deg: float | None, factor: float | None, sigma_limit: float | None
) -> tuple[str, str]:
    """The tolerance the way the certificate writes it, and the σ limit it implies.

    A tolerance bounds k·σ by L; the limit on σ itself is L/k. Returns e.g.
    ``("k·σ ≤ 1.00° (k = 2.00)", "σ limit = L/k = 0.500°")``, in the page's number format;
    ``("", "σ limit = 0.500°")`` when only the σ limit is known and ``("", "")`` without one.
    """
    if limit_deg is None or not factor:
        if sigma_limit is None:
            return "", ""
        return "", _("σ limit = %(s)s°") % {"s": sig(sigma_limit)}
    tolerance = _("k·σ ≤ %(L)s° (k = %(k)s)") % {"L": sig(limit_deg), "k": sig(factor)}
    return tolerance, _("σ limit = L/k = %(s)s°") % {"s": sig(limit_deg / factor)}


def _group_limit(g: GroupStats | None) -> str:
    if g is None:
        return ""
    tolerance, sigma_text = limit_texts(g.limit_deg, g.sigma_factor, g.sigma_limit)
    return f"{tolerance}; {sigma_text}" if tolerance else sigma_text


def _iso(t) -> str | None:
    return None if t is None else t.isoformat()


def _labels() -> dict[str, str]:
    return {
        "sigma": _("σ of the device, °"),
        "devices": _("devices"),
        "passed": _("passed"),
        "failed": pgettext("verdict", "failed"),
        "limit": _("σ limit = L/k"),
        "batch": _("batch"),
        "order": _("test order"),
        "mr": _("moving range, °"),
        "centre": _("centre line"),
        "ucl": _("UCL"),
        "lcl": _("LCL"),
        "beyond": _("beyond the control limits"),
        "bench": _("bench"),
        "sea": _("sea trial"),
        "bench_sigma": _("bench, mean σ"),
        "sea_sigma": _("sea trial, mean σ"),
        "mean_sigma": _("mean σ, ° (± s)"),
        "tested_at": _("tested at"),
        "runs": _("runs"),
    }


def _signal_data(c) -> dict:
    """Warning lines and the run-rule marks of the I chart (drawn as their own traces)."""
    return {
        "ucl_warn": c.ucl_warning,
        "lcl_warn": c.lcl_warning,
        "rule_set": c.rule_set,
        "warn_label": _("warning limit (2σ)"),
        "signal_label": _("run-rule signal"),
        "signal": [",".join(p.rules) for p in c.points],
    }


def dashboard_plot_data(d: Dashboard) -> dict:
    """Histogram, boxes, I-MR chart, bench and sea-trial bars of the dashboard."""
    h, c = d.histogram, d.control
    out: dict[str, Any] = {
        "labels": _labels(),
        "separators": separators(),
        "group": d.focus.label if d.focus else "",
        "limit": d.focus.sigma_limit if d.focus else None,
        # Written in Python in the page's number format (the decimal comma in Russian).
        "limit_text": _group_limit(d.focus),
        "limit_short": limit_texts(d.focus.limit_deg, d.focus.sigma_factor, d.focus.sigma_limit)[1]
        if d.focus
        else "",
        "histogram": {
            "edges": list(h.edges),
            "counts": list(h.counts),
            "passed": list(h.passed),
            "failed": list(h.failed),
            "width": h.width,
        },
        "boxes": [
            {
                "batch": b.batch,
                "n": b.n,
                "q1": b.q1,
                "median": b.median,
                "q3": b.q3,
                # The whiskers reach the batch's least and greatest σ: plotly names the
                # fences "min" and "max" on hover, so they must be the batch's own min and
                # max (the batch table's "max σ"), never a Tukey fence below the mean.
                "lower": b.minimum,
                "upper": b.maximum,
                "mean": b.mean,
            }
            for b in d.boxes
        ],
        "control": {
            "seq": [p.seq for p in c.points],
            "sigma": [p.sigma for p in c.points],
            "mr": [p.moving_range for p in c.points],
            "beyond_x": [p.beyond_x for p in c.points],
            "beyond_mr": [p.beyond_mr for p in c.points],
            "text": [f"{p.serial} · {p.batch} · {p.tested_at:%Y-%m-%d}" for p in c.points],
            "xbar": c.xbar,
            "ucl_x": c.ucl_x,
            "lcl_x": c.lcl_x,
            "mr_bar": c.mr_bar,
            "ucl_mr": c.ucl_mr,
            "n": c.n,
            **_signal_data(c),
            # The lines' values as the page writes numbers (decimal comma in Russian).
            "texts": {
                k: ("" if v is None else sig(v))
                for k, v in (
                    ("xbar", c.xbar),
                    ("ucl_x", c.ucl_x),
                    ("lcl_x", c.lcl_x),
                    ("mr_bar", c.mr_bar),
                    ("ucl_mr", c.ucl_mr),
                    ("limit", d.focus.sigma_limit if d.focus else None),
                )
            },
        },
        # Benches of the focus group only: one model and profile, so one scale and one limit.
        "benches": [
            {
                "bench": b.bench,
                "mean": b.mean_sigma,
                "sd": b.sd_sigma,
                "runs": b.runs,
                "pass_rate": b.pass_rate,
            }
            for b in d.benches
            if d.focus
            and (b.device_model_id, b.profile_id) == (d.focus.device_model_id, d.focus.profile_id)
        ],
        "bench_sea": next(
            (
                b.sea_sigma
                for b in d.benches
                if d.focus
                and (b.device_model_id, b.profile_id)
                == (d.focus.device_model_id, d.focus.profile_id)
            ),
            None,
        ),
        "sea": [
            {"group": f"{s.device_model} · {s.profile}", "bench": s.bench_sigma, "sea": s.sea_sigma}
            for s in d.sea_trials
            if s.sea_sigma is not None
        ],
    }
    sea = out["bench_sea"]
    out["bench_sea_text"] = "" if sea is None else f"{out['labels']['sea_sigma']} {sig(sea)}°"
    return out


def batch_plot_data(b: BatchDetail) -> dict:
    """σ of each tested device of a batch against its σ limit."""
    tested = [x for x in b.devices if x.sigma is not None]
    return {
        "labels": _labels(),
        "separators": separators(),
        "devices": {
            "serial": [x.serial for x in tested],
            "sigma": [x.sigma for x in tested],
            "limit": [x.sigma_limit for x in tested],
            "verdict": [x.verdict for x in tested],
        },
    }


def device_plot_data(h: DeviceHistory) -> dict:
    """σ of a device's counting runs over time against their σ limit."""
    runs = [r for r in reversed(h.runs) if r.sigma is not None and r.counts]
    return {
        "labels": _labels(),
        "separators": separators(),
        "runs": {
            "tested_at": [_iso(r.tested_at) for r in runs],
            "sigma": [r.sigma for r in runs],
            "limit": [r.sigma_limit for r in runs],
            "verdict": [r.verdict for r in runs],
            "bench": [r.bench for r in runs],
        },
    }
