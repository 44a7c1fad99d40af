"""The deterministic method: one sine at a time, the amplitudes × periods table.

The classic bench test drives the bench with a sine of known period (3, 5, 7, 10 s) and
amplitude (±2°, ±5°, ±10°) and compares the device with the bench. Gryazin & Belova (2025)
report the RMS error of each run in a table and show that it does not predict the error at
sea; this module reproduces that table so both methods can be run on one device.

References
----------
.. [1] D. G. Gryazin, O. O. Belova, "Method of estimating the error of navigation devices using
   laboratory benches under conditions close to operation on board a ship", Gyroscopy and
   Navigation, 2025, vol. 33, no. 2 (129), pp. 131–141 (deterministic table of the
   inclinometer's RMS error).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from analysis.angles import wrap_deg
from analysis.errors import AnalysisError, RecordTooShortError

__all__ = [
    "DeterministicTable",
    "HarmonicRun",
    "SineFit",
    "deterministic_table",
    "fit_sine",
    "harmonic_cell_from_name",
    "harmonic_run",
]


# The harmonic file-name grammar: a keyword, an optional ``-``/``_``/``=``, a number (``.``,
# ``,`` or ``p`` as decimal mark), an optional unit; terms separated by anything but a letter
# or digit, or written back to back (``A5T7``); a keyword is not the tail of a word.
_NUM = r"\d+(?:[.,p]\d+)?"
_AMP_KW = r"amplitude|ampl|amp|a"
_PER_KW = r"period|per|t|p"
_CELL_TERM = re.compile(
    rf"(?<![a-z])(?:(?:{_AMP_KW})[-_=]?(?P<amp>{_NUM})(?:deg)?"
    rf"|(?:{_PER_KW})[-_=]?(?P<per>{_NUM})(?:sec|s)?)"
    rf"(?=$|[^a-z0-9]|(?:{_AMP_KW}|{_PER_KW})\d)",
    re.IGNORECASE,
)


def harmonic_cell_from_name(name: str) -> tuple[float | None, float | None]:
    """Amplitude (deg) and period (s) of a harmonic run named in its file name.

    The one grammar of the CLI (``dynerr deterministic``) and the web upload of a series.
    The stem (``name`` without its extension) is read left to right as terms:

    - amplitude: ``a``, ``amp``, ``ampl`` or ``amplitude``, then the number, optionally ``deg``;
    - period: ``t``, ``p``, ``per`` or ``period``, then the number, optionally ``s``/``sec``;

    a keyword may be followed by ``-``, ``_`` or ``=``; the decimal mark is ``.``, ``,`` or
    ``p`` (``A2p5`` is 2.5°); a term starts at the beginning or after a character that is not
    a letter (so ``data5`` names nothing) and ends at the end, before a character that is
    neither a letter nor a digit, or where the next term begins (``A5T7``). The first term of
    each kind counts; the order does not matter (``run_T7_A5`` is 5°, 7 s).

    Parameters
    ----------
    name : str
        File name or stem, e.g. ``amp2.5_per10s.csv``, ``ampl5_T7``, ``run_T7_A5.nmea``.

    Returns
    -------
    (amplitude_deg, period_s) : tuple of float or None
        None for a quantity the name does not give.
    """
    stem = str(name).replace("\\", "/").rsplit("/", 1)[-1]
    # The extension starts with a letter (``.csv``; ``.5_per10s`` is a number's decimals).
    stem = re.sub(r"\.[a-z][a-z0-9]{0,7}$", "", stem, flags=re.IGNORECASE)
    amp = per = None
    for m in _CELL_TERM.finditer(stem):  # the terms of one file name
        if m.group("amp") is not None and amp is None:
            amp = _name_number(m.group("amp"))
        elif m.group("per") is not None and per is None:
            per = _name_number(m.group("per"))
    return amp, per


def _name_number(text: str) -> float:
    return float(text.replace(",", ".").replace("p", ".").replace("P", "."))


@dataclass(frozen=True)
class SineFit:
    """Least-squares sine ``v(t) ≈ offset + amplitude·sin(2πt/T + phase)``.

    Attributes
    ----------
    period_s : float
        ``T``, s (given, not fitted).
    amplitude : float
        ≥ 0, in the unit of the data (deg).
    phase_deg : float
        In (−180°, 180°], at ``t = 0``.
    offset : float
        Constant term, unit of the data.
    residual_rms : float
        RMS of the data minus the fitted sine.
    n : int
        Samples used.
    """

    period_s: float
    amplitude: float
    phase_deg: float
    offset: float
    residual_rms: float
    n: int

    def __call__(self, t) -> np.ndarray:
        """The fitted sine at times `t` (s)."""
        w = 2.0 * np.pi / self.period_s
        return self.offset + self.amplitude * np.sin(
            w * np.asarray(t, dtype=float) + np.radians(self.phase_deg)
        )

    def to_dict(self) -> dict:
        return {
            "period_s": float(self.period_s),
            "amplitude": float(self.amplitude),
            "phase_deg": float(self.phase_deg),
            "offset": float(self.offset),
            "residual_rms": float(self.residual_rms),
            "n": int(self.n),
        }


@dataclass(frozen=True)
class HarmonicRun:
    """One deterministic run: bench sine ``x``, device ``y``, error ``y − x``.

    Attributes
    ----------
    period_s : float
        Bench period, s.
    amplitude_deg : float
        Row label of the table: the nominal amplitude if given, else the fitted bench amplitude.
    amplitude_x_deg, amplitude_y_deg : float
        Fitted amplitudes of bench and device, deg.
    gain : float
        ``amplitude_y/amplitude_x``.
    phase_lag_deg : float
        Phase of the bench minus phase of the device, in (−180°, 180°]; positive when the
        device lags.
    lag_s : float
        ``phase_lag_deg/360·T``, s.
    rms_error_deg : float
        ``√mean((y − x)²)`` over the whole periods of the record, deg: the table's value.
    mean_error_deg, sigma_error_deg : float
        Mean and standard deviation of ``y − x`` over the same samples, deg.
    error_fundamental_deg : float
        Amplitude of the error's component at the bench period, deg; for a linear device
        ``= A_x·|H − 1|``.
    n_periods, n : int
        Whole periods and samples used.
    residual_rms_x_deg, residual_rms_y_deg : float
        How far bench and device are from a pure sine, deg.
    source : str
        Log name, when known.
    """

    period_s: float
    amplitude_deg: float
    amplitude_x_deg: float
    amplitude_y_deg: float
    gain: float
    phase_lag_deg: float
    lag_s: float
    rms_error_deg: float
    mean_error_deg: float
    sigma_error_deg: float
    error_fundamental_deg: float
    n_periods: int
    n: int
    residual_rms_x_deg: float
    residual_rms_y_deg: float
    source: str = ""

    def to_dict(self) -> dict:
        out: dict[str, float | int | str] = {
            k: float(v) for k, v in self.__dict__.items() if isinstance(v, float)
        }
        out.update(n_periods=int(self.n_periods), n=int(self.n), source=self.source)
        return out


@dataclass(frozen=True)
class DeterministicTable:
    """RMS error on an amplitudes × periods grid (the paper's deterministic table).

    Attributes
    ----------
    amplitudes_deg : tuple of float
        Rows, increasing.
    periods_s : tuple of float
        Columns, increasing.
    rms_deg : tuple of tuple of (float or None)
        ``rms_deg[i][j]``: RMS error at amplitude i and period j; None where no run.
    cells : dict
        ``(amplitude, period) → HarmonicRun``.
    worst : tuple of float
        ``(amplitude_deg, period_s, rms_deg)`` of the largest RMS error.
    """

    amplitudes_deg: tuple[float, ...]
    periods_s: tuple[float, ...]
    rms_deg: tuple[tuple[float | None, ...], ...]
    cells: dict
    worst: tuple[float, float, float]

    def to_dict(self) -> dict:
        return {
            "amplitudes_deg": [float(a) for a in self.amplitudes_deg],
            "periods_s": [float(p) for p in self.periods_s],
            "rms_deg": [[None if v is None else float(v) for v in row] for row in self.rms_deg],
            "worst": {
                "amplitude_deg": float(self.worst[0]),
                "period_s": float(self.worst[1]),
                "rms_deg": float(self.worst[2]),
            },
            "runs": [
                self.cells[k].to_dict()
                for k in sorted(self.cells, key=lambda key: (key[0], key[1]))
            ],
        }


def fit_sine(t, v, *, period_s: float) -> SineFit:
    """Least-squares sine of known period.

    Parameters
    ----------
    t : array_like
        Time, s, increasing.
    v : array_like
        Values (deg).
    period_s : float
        Period ``T``, s.

    Returns
    -------
    SineFit

    Notes
    -----
    Linear least squares on ``v ≈ c + a·sin ωt + b·cos ωt``, ``ω = 2π/T``; then
    ``amplitude = √(a² + b²)``, ``phase = atan2(b, a)``. Unbiased for any sampling when the
    period is known; exact for a noise-free sine.
    """
    t, v = _series(t, v, "v")
    if not (math.isfinite(period_s) and period_s > 0):
        raise AnalysisError(f"period_s must be a positive number of seconds, got {period_s}")
    w = 2.0 * np.pi / period_s
    tt = t - t[0]  # conditioning; the phase is moved back to t = 0 below
    A = np.column_stack((np.ones_like(tt), np.sin(w * tt), np.cos(w * tt)))
    coef, *_ = np.linalg.lstsq(A, v, rcond=None)
    c, a, b = coef
    phase0 = math.atan2(b, a) - w * t[0]
    resid = v - A @ coef
    return SineFit(
        period_s=float(period_s),
        amplitude=float(math.hypot(a, b)),
        phase_deg=float(wrap_deg(math.degrees(phase0))),
        offset=float(c),
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        n=int(t.size),
    )


def harmonic_run(
    t,
    x,
    y,
    *,
    period_s: float,
    amplitude_deg: float | None = None,
    heading: bool = False,
    source: str = "",
) -> HarmonicRun:
    """RMS error, gain and phase lag of one harmonic bench run.

    Parameters
    ----------
    t : array_like
        Time, s, increasing, evenly sampled.
    x, y : array_like
        Bench and device angles, deg.
    period_s : float
        Bench period, s.
    amplitude_deg : float, optional
        Nominal bench amplitude (the table's row); default the fitted bench amplitude.
    heading : bool
        Headings: the error is wrapped into (−180°, 180°] and the angles unwrapped for the fits.
    source : str
        Log name, carried into the result.

    Returns
    -------
    HarmonicRun

    Raises
    ------
    RecordTooShortError
        Less than one whole period.

    Notes
    -----
    The statistics use the largest whole number of periods from the start of the record, so
    the RMS of a periodic error is not biased by a part period. For a linear device with
    ``H(f)`` at the bench frequency, ``gain = |H|``, ``phase_lag = −arg H`` and
    ``rms_error² = mean² + A_x²·|H − 1|²/2`` (plus noise variance).
    """
    t, x = _series(t, x, "x")
    _, y = _series(t, y, "y")
    if not (math.isfinite(period_s) and period_s > 0):
        raise AnalysisError(f"period_s must be a positive number of seconds, got {period_s}")
    span = t[-1] - t[0]
    dt = span / (t.size - 1)
    k = math.floor((span + dt) / period_s + 1e-9)
    if k < 1:
        raise RecordTooShortError(
            f"record of {span + dt:.4g} s is shorter than one period of {period_s:g} s",
            duration_s=float(span + dt),
            required_s=float(period_s),
        )
    use = t < t[0] + k * period_s - 0.5 * dt
    t, x, y = t[use], x[use], y[use]
    if heading:
        e = wrap_deg(y - x)
        x = np.unwrap(x, period=360.0)
        y = x + e
    else:
        e = y - x
    fx = fit_sine(t, x, period_s=period_s)
    fy = fit_sine(t, y, period_s=period_s)
    fe = fit_sine(t, e, period_s=period_s)
    if not fx.amplitude > 0:
        raise AnalysisError("the bench signal has no component at the bench period")
    lag = float(wrap_deg(fx.phase_deg - fy.phase_deg))
    return HarmonicRun(
        period_s=float(period_s),
        amplitude_deg=float(fx.amplitude if amplitude_deg is None else amplitude_deg),
        amplitude_x_deg=fx.amplitude,
        amplitude_y_deg=fy.amplitude,
        gain=fy.amplitude / fx.amplitude,
        phase_lag_deg=lag,
        lag_s=lag / 360.0 * period_s,
        rms_error_deg=float(np.sqrt(np.mean(e**2))),
        mean_error_deg=float(np.mean(e)),
        sigma_error_deg=float(np.std(e)),
        error_fundamental_deg=fe.amplitude,
        n_periods=k,
        n=int(t.size),
        residual_rms_x_deg=fx.residual_rms,
        residual_rms_y_deg=fy.residual_rms,
        source=str(source),
    )


def deterministic_table(
    runs: Iterable[HarmonicRun],
    *,
    amplitudes: Iterable[float] | None = None,
    periods: Iterable[float] | None = None,
    rel_tol: float = 0.1,
) -> DeterministicTable:
    """Arrange harmonic runs into the amplitudes × periods table, with the worst cell.

    Parameters
    ----------
    runs : iterable of HarmonicRun
        One run per cell.
    amplitudes, periods : iterable of float, optional
        The grid (e.g. ``(2, 5, 10)`` deg and ``(3, 5, 7, 10)`` s). Each run goes to the
        grid value nearest to its amplitude/period within `rel_tol`; cells without a run are
        None. Default: the distinct values of the runs (amplitude to 0.01°, period to 1 ms).
    rel_tol : float
        Relative distance allowed between a run and its grid value.

    Returns
    -------
    DeterministicTable

    Raises
    ------
    AnalysisError
        No runs, a run off the grid, or two runs in one cell.
    """
    runs = list(runs)
    if not runs:
        raise AnalysisError("no harmonic runs to tabulate")
    amp_grid = None if amplitudes is None else sorted(float(a) for a in amplitudes)
    per_grid = None if periods is None else sorted(float(p) for p in periods)
    cells: dict[tuple[float, float], HarmonicRun] = {}
    for run in runs:
        a = _snap(run.amplitude_deg, amp_grid, rel_tol, "amplitude", "°", run, 2)
        p = _snap(run.period_s, per_grid, rel_tol, "period", " s", run, 3)
        if (a, p) in cells:
            other = cells[(a, p)]
            raise AnalysisError(
                f"two runs in the cell ±{a:g}°, T = {p:g} s "
                f"({other.source or 'unnamed'} and {run.source or 'unnamed'}); "
                "expected one run per amplitude and period"
            )
        cells[(a, p)] = run
    rows = tuple(amp_grid) if amp_grid is not None else tuple(sorted({k[0] for k in cells}))
    cols = tuple(per_grid) if per_grid is not None else tuple(sorted({k[1] for k in cells}))
    table = tuple(
        tuple(cells[(a, p)].rms_error_deg if (a, p) in cells else None for p in cols) for a in rows
    )
    (wa, wp), wrun = max(cells.items(), key=lambda kv: kv[1].rms_error_deg)
    return DeterministicTable(
        amplitudes_deg=rows,
        periods_s=cols,
        rms_deg=table,
        cells=cells,
        worst=(wa, wp, wrun.rms_error_deg),
    )


def _snap(value, grid, rel_tol, what, unit, run, ndigits):
    if grid is None:
        return round(float(value), ndigits)
    best = min(grid, key=lambda g: abs(g - value))
    if abs(best - value) > rel_tol * abs(best):
        who = f"run {run.source}" if run.source else "a run"
        raise AnalysisError(
            f"{who} has {what} {value:g}{unit}, not within {100 * rel_tol:.0f} % of "
            f"the grid ({', '.join(f'{g:g}' for g in grid)}{unit})"
        )
    return best


def _series(t, v, name):
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if t.ndim != 1 or v.shape != t.shape:
        raise AnalysisError(f"t and {name} must be 1-D of one length, got {t.shape}, {v.shape}")
    if t.size < 4:
        raise RecordTooShortError(f"{t.size} samples are too few for a sine fit (expected ≥ 4)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise AnalysisError(f"t and {name} must be finite")
    d = np.diff(t)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0]) + 1
        raise AnalysisError(
            f"time must increase: t[{i}] = {t[i]:g} s follows t[{i - 1}] = {t[i - 1]:g} s"
        )
    return t, v
