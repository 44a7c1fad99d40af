"""Constants and small helpers every statistic shares."""

from __future__ import annotations

import math

from django.utils.translation import gettext_lazy as _

from dynerr_web.certification.models import Verdict
from dynerr_web.certification.standing import PASSING_VERDICTS

#: I-MR chart factors for moving ranges of two: E2 = 3/d2, d2 = 1.128; D4 = 3.267 ([1]).
E2 = 2.66
D4 = 3.267
#: Share of the error variance above which a band explains a failure; the same 20 % share above
#: which ``analysis.spectral`` names a band in its findings.
FINDING_SHARE = 0.2
#: Default number of points the control chart draws (its limits use every point).
CONTROL_POINTS = 500
#: Batches drawn as boxes (the most recently tested ones).
BOX_BATCHES = 24
#: Default confidence of the capability interval.
CONFIDENCE = 0.95

#: Fraction of a bin by which σ/w is raised before the floor (see :func:`histogram`).
_EDGE_NUDGE = 1e-9

PASS, FAIL, NO_TOLERANCE = "pass", "fail", "no_tolerance"
_PASSING = tuple(Verdict(v) for v in PASSING_VERDICTS)
_FAILING = tuple(v for v in Verdict if v not in _PASSING)

FAILURE_CATEGORIES = {
    "drift": _("low-frequency drift"),
    "noise": _("high-frequency noise"),
    "motion": _("error in the motion band"),
    "mean": _("systematic (mean) error"),
    "unclassified": _("unclassified (no band split stored)"),
}


# --------------------------------------------------------------------------------------------
# helpers


def _sd(n: int, s1: float | None, s2: float | None) -> float | None:
    """Sample standard deviation ``√((Σx² − (Σx)²/n)/(n − 1))`` from aggregated sums.

    From the sums rather than ``StdDev``: the deciding rows are grouped in a wrapping SELECT,
    and Django's SQLite ``STDDEV_SAMP`` raises on a group of one value anyway. σ values are
    O(0.1–10°) with spreads far above 1e-8 of their size, so the cancellation costs no
    visible digit.
    """
    if n is None or n < 2 or s1 is None:
        return None
    assert s2 is not None  # Σx² and Σx are aggregated over the same rows: both or neither
    var = (s2 - s1 * s1 / n) / (n - 1)
    # Equal values leave a rounding residue of the order of eps·Σx²/n, not a spread.
    if var <= 1e-12 * s2 / n:
        return 0.0
    return math.sqrt(var)


def _rate(passed: int, failed: int) -> float | None:
    return passed / (passed + failed) if passed + failed else None


def _model_label(manufacturer: str | None, name: str | None) -> str:
    return " ".join(p for p in (manufacturer, name) if p)


def _profile_label(name: str | None, version: int | None) -> str:
    if name is None:
        return str(_("no profile"))
    return f"{name} v{version}"
