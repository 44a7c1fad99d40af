"""Static error on N headings and the deviation fit ``δ(ψ) = A + B sin ψ + C cos ψ + D sin 2ψ
+ E cos 2ψ``.

The record holds the turntable still on N headings (ISO 22090-2:2014: at least four,
equidistant); on each hold the device's mean error ``δ_i = mean(y − x)`` is its static error
there. Limits: THD ±1.0° (MSC.116(73)), magnetic THD ±1.0° (95 %) (ISO 22090-2), magnetic
compass class A ±0.5°, class B ±1.5°.

References
----------
.. [1] N. Bowditch, "The American Practical Navigator", NGA Pub. 9, 2019 ed., ch. 6
   (the deviation coefficients A–E).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.typetests import presets
from analysis.typetests._common import (
    Check,
    ResultMixin,
    TypeTestError,
    check_series,
    judge,
    pair_series,
    runs,
)

__all__ = ["DeviationFit", "StaticResult", "deviation_fit", "static_error"]

REST_RATE_DPS = 0.05
MIN_HEADINGS = 4
#: Presets whose clause asks for equidistant headings (ISO 22090-2:2014: "at least four
#: equidistant headings"): uneven holds are refused under them.
EQUIDISTANT_PRESETS = frozenset({"iso22090-2"})
FIT_TERMS = 5


@dataclass(frozen=True)
class DeviationFit(ResultMixin):
    """Least-squares coefficients of ``δ(ψ) = A + B sin ψ + C cos ψ + D sin 2ψ + E cos 2ψ``.

    Attributes
    ----------
    coefficients_deg : dict
        ``{"A": …, "B": …, "C": …, "D": …, "E": …}``, deg.
    U_deg : dict
        Expanded uncertainty (k = 2) of each: ``2·s·√((XᵀX)⁻¹_jj)``, s the residual standard
        deviation with N − 5 degrees of freedom; None when N = 5.
    residual_rms_deg : float
        RMS of ``δ_i − δ̂(ψ_i)``, deg.
    n : int
    """

    coefficients_deg: dict
    U_deg: dict
    residual_rms_deg: float
    n: int

    def deviation(self, psi_deg) -> np.ndarray:
        """δ̂(ψ), deg."""
        c = self.coefficients_deg
        p = np.deg2rad(np.asarray(psi_deg, dtype=float))
        return (
            c["A"]
            + c["B"] * np.sin(p)
            + c["C"] * np.cos(p)
            + c["D"] * np.sin(2 * p)
            + c["E"] * np.cos(2 * p)
        )


def deviation_fit(heading_deg, deviation_deg) -> DeviationFit:
    """Fit the five deviation coefficients to deviations observed on N ≥ 5 headings.

    Parameters
    ----------
    heading_deg : array_like
        Magnetic headings ψ_i, deg.
    deviation_deg : array_like
        Deviations δ_i (compass − magnetic), deg.

    Returns
    -------
    DeviationFit

    Raises
    ------
    TypeTestError
        ``too_few_headings``: fewer than five headings, or headings that do not separate the
        terms (a singular design, e.g. all within one pair of opposite headings).

    Notes
    -----
    On N equidistant headings (N ≥ 5) the columns are orthogonal and the fit is the
    discrete Fourier series: ``A = mean δ``, ``B = (2/N) Σ δ sin ψ`` …
    """
    psi, d = check_series(heading_deg, deviation_deg, names=("headings", "deviations"), min_n=1)
    if psi.size < FIT_TERMS:
        raise TypeTestError(
            f"{psi.size} headings: the deviation fit A–E needs at least {FIT_TERMS}",
            code="too_few_headings",
            params={"n": int(psi.size), "min_n": FIT_TERMS},
        )
    p = np.deg2rad(psi)
    X = np.column_stack([np.ones_like(p), np.sin(p), np.cos(p), np.sin(2 * p), np.cos(2 * p)])
    if np.linalg.matrix_rank(X) < FIT_TERMS:
        raise TypeTestError(
            "the headings do not separate the five deviation terms: spread them round the card",
            code="too_few_headings",
            params={"n": int(psi.size), "min_n": FIT_TERMS},
        )
    coef, *_ = np.linalg.lstsq(X, d, rcond=None)
    res = d - X @ coef
    dof = psi.size - FIT_TERMS
    names = "ABCDE"
    U: dict[str, float | None]
    if dof > 0:
        s2 = float(res @ res) / dof
        se = np.sqrt(s2 * np.diag(np.linalg.inv(X.T @ X)))
        U = {k: float(2 * v) for k, v in zip(names, se, strict=True)}
    else:
        U = dict.fromkeys(names)
    return DeviationFit(
        coefficients_deg={k: float(v) for k, v in zip(names, coef, strict=True)},
        U_deg=U,
        residual_rms_deg=float(np.sqrt(np.mean(res**2))),
        n=int(psi.size),
    )


@dataclass(frozen=True)
class StaticResult(ResultMixin):
    """Static error on the holds of a record.

    Attributes
    ----------
    headings_deg : tuple of float
        Mean reference heading of each hold, deg.
    errors_deg : tuple of float
        δ_i, the mean device error on each hold, deg.
    u_deg : tuple of float
        Standard uncertainty of each δ_i: ``√(s_i²/n_i + q_x²/12 + q_y²/12)``.
    equidistant : bool
        The headings are 360/N apart within `spacing_tolerance_deg`.
    static_error_deg : float
        ``max |δ_i|``, deg.
    static_error_95_deg : float
        ``2·√(mean δ_i²)``: the bound 95 % of headings' errors stay within when δ over the
        headings is normal about zero (this module's reading of ISO 22090-2's "±1.0° (95 %)").
    fit : DeviationFit or None
        With five headings or more.
    checks : tuple of Check
    verdict : str
    preset : str
    """

    headings_deg: tuple[float, ...]
    errors_deg: tuple[float, ...]
    u_deg: tuple[float, ...]
    equidistant: bool
    static_error_deg: float
    static_error_95_deg: float
    fit: DeviationFit | None
    checks: tuple[Check, ...]
    verdict: str
    preset: str


def static_error(
    reference,
    device,
    fs: float,
    *,
    preset: str | None = None,
    rule: str = "simple",
    min_hold_s: float = 10.0,
    settle_s: float = 5.0,
    spacing_tolerance_deg: float = 5.0,
    resolution_ref_deg: float = 0.0,
    resolution_dev_deg: float = 0.0,
) -> StaticResult:
    """Static error of a device held on N headings, and its deviation fit.

    Parameters
    ----------
    reference, device : array_like
        Turntable and device headings, deg, the turntable stopping on each test heading.
    fs : float
        Sample rate, Hz.
    preset : {"msc116", "iso22090-2", "iso25862-a", "iso25862-b"}, optional
    rule : {"simple", "guarded", "non_binary"}
    min_hold_s : float
        A hold: the reference's |rate| < 0.05°/s for at least this long, s.
    settle_s : float
        Left out at the start of each hold (the device coming to rest), s.
    spacing_tolerance_deg : float
        Largest departure from 360/N spacing still called equidistant, deg.
    resolution_ref_deg, resolution_dev_deg : float
        Reading steps, deg.

    Returns
    -------
    StaticResult

    Raises
    ------
    TypeTestError
        ``too_few_headings``: fewer than four holds (or two holds on one heading);
        ``not_equidistant``: uneven headings under a preset that asks for equidistant ones
        (``iso22090-2``);
        ``not_same_length``, ``not_finite``, ``record_too_short``, ``bad_rate``.
    """
    fs, x, _, e, w = pair_series(reference, device, fs)
    holds = runs(np.abs(w) < REST_RATE_DPS, math.ceil(min_hold_s * fs))
    skip = round(settle_s * fs)
    hd, dev, us = [], [], []
    q2 = (resolution_ref_deg**2 + resolution_dev_deg**2) / 12.0
    for a, b in holds:
        a2 = min(a + skip, b - 1)
        xs = np.deg2rad(x[a2:b])
        hd.append(
            float(np.mod(np.rad2deg(np.arctan2(np.sin(xs).mean(), np.cos(xs).mean())), 360.0))
        )
        es = e[a2:b]
        dev.append(float(es.mean()))
        s = float(es.std(ddof=1)) if es.size > 1 else 0.0
        us.append(math.sqrt(s * s / es.size + q2))
    # one heading visited twice (the first and last hold of a full turn) is one heading
    if len(hd) >= 2 and abs(((hd[-1] - hd[0]) + 180) % 360 - 180) < spacing_tolerance_deg:
        hd, dev, us = hd[:-1], dev[:-1], us[:-1]
    if len(hd) < MIN_HEADINGS:
        raise TypeTestError(
            f"{len(hd)} distinct headings held for {min_hold_s:g} s: the static test needs at "
            f"least {MIN_HEADINGS}",
            code="too_few_headings",
            params={"n": len(hd), "min_n": MIN_HEADINGS},
        )
    srt = np.sort(np.array(hd))
    gaps = np.diff(np.concatenate([srt, [srt[0] + 360.0]]))
    equi = bool(np.max(np.abs(gaps - 360.0 / len(hd))) <= spacing_tolerance_deg)
    if not equi and preset in EQUIDISTANT_PRESETS:
        raise TypeTestError(
            f"the {len(hd)} headings are not 360/{len(hd)}° apart (within "
            f"{spacing_tolerance_deg:g}°): the {preset} test asks for equidistant headings",
            code="not_equidistant",
            params={"n": len(hd), "gaps_deg": [float(g) for g in gaps]},
        )
    d = np.array(dev)
    k = int(np.argmax(np.abs(d)))
    se = float(np.max(np.abs(d)))
    se95 = float(2.0 * np.sqrt(np.mean(d**2)))
    fit = deviation_fit(hd, dev) if len(hd) >= FIT_TERMS else None
    checks = []
    for name, lim in presets.limits("static", preset).items():
        value, U = (
            (se95, 2.0 * math.sqrt(float(np.mean(np.square(us)))))
            if name.endswith("_95")
            else (se, 2.0 * us[k])
        )
        checks.append(judge(name, value, lim.value_at(), U=U, rule=rule, source=lim.source()))
    return StaticResult(
        headings_deg=tuple(hd),
        errors_deg=tuple(dev),
        u_deg=tuple(us),
        equidistant=equi,
        static_error_deg=se,
        static_error_95_deg=se95,
        fit=fit,
        **presets.outcome("static", preset, checks),
    )
