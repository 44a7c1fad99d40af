"""What each kind of reference case computes: inputs in, ``{quantity: obtained}`` out.

One function per kind (``docs/validation/reference-cases.md`` describes each kind's inputs and
quantities for a second implementation). A kind that cannot run here (the real logs are not on
this machine) raises :class:`CaseSkipped` with the reason; the report keeps it as a skip, never
as a pass.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from analysis.errors import AnalysisError

__all__ = ["RUNNERS", "CaseSkipped", "real_data_root", "sines"]

#: Where the real third-party logs are, relative to the repository root (``DYNERR_REAL_DATA``
#: overrides it).
REAL_DATA_DEFAULT = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


class CaseSkipped(Exception):
    """The case cannot run on this machine; ``str()`` says why."""


def real_data_root(override: str | os.PathLike | None = None) -> Path:
    """The folder of the real logs: `override`, else ``$DYNERR_REAL_DATA``, else
    ``../shared/data/real`` beside the repository."""
    if override:
        return Path(override)
    env = os.environ.get("DYNERR_REAL_DATA")
    return Path(env) if env else REAL_DATA_DEFAULT


def sines(components, fs: float, n: int) -> np.ndarray:
    """``Σ_i A_i·sin(2π·f_i·k/fs + φ_i)`` for ``k = 0 … n−1``, deg.

    Parameters
    ----------
    components : sequence of (float, float, float)
        ``(A_i, f_i, φ_i)``: amplitude (deg), frequency (Hz), phase (deg).
    fs : float
        Sample rate, Hz.
    n : int
        Samples.

    Returns
    -------
    ndarray
        The sum of the sines at the sample times, deg (zeros for no component).
    """
    t = np.arange(int(n)) / float(fs)
    out = np.zeros(t.size)
    for a, f, phase in components:
        out += float(a) * np.sin(2.0 * np.pi * float(f) * t + math.radians(float(phase)))
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _checked_file(path: Path, sha256: str | None) -> Path:
    if not path.is_file():
        raise CaseSkipped(f"input {path.name} is not on this machine")
    if sha256 and _sha256(path) != sha256:
        raise AnalysisError(f"input {path.name}: SHA-256 differs from the case's {sha256[:12]}…")
    return path


def _signal(spec: dict, case_dir: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """Reference x, device y and fs of a ``signal`` input (``sines`` generator or ``csv``)."""
    fs = float(spec["fs_hz"])
    if spec.get("generator") == "sines":
        n = int(spec["n"])
        x = sines(spec.get("reference", ()), fs, n)
        return x, x + sines(spec.get("error", ()), fs, n), fs
    if "csv" in spec:
        path = _checked_file(case_dir / spec["csv"], spec.get("sha256"))
        data = np.genfromtxt(path, delimiter=",", names=True)
        return (
            np.asarray(data[spec.get("reference_column", "reference_deg")], dtype=float),
            np.asarray(data[spec.get("device_column", "device_deg")], dtype=float),
            fs,
        )
    raise AnalysisError("a signal is either {'generator': 'sines', …} or {'csv': …}")


def _evaluate_options(options: dict) -> dict:
    out: dict = {}
    for key, name in (
        ("method", "method"),
        ("window", "window"),
        ("max_lag_s", "max_lag_s"),
        ("nperseg", "nperseg"),
        ("resolution_hz", "resolution_hz"),
        ("detrend", "detrend"),
        ("heading", "heading"),
    ):
        if key in options:
            out[name] = options[key]
    if "motion_band_hz" in options:
        out["motion_band"] = tuple(options["motion_band_hz"])
    if "band_hz" in options:
        out["band"] = tuple(options["band_hz"])
    return out


def _evaluation_quantities(ev) -> dict[str, float]:
    out = {
        "sigma_deg": ev.sigma,
        "sigma_time_deg": ev.sigma_time,
        "mean_deg": ev.mean,
        "rms_deg": ev.rms,
        "sigma_ci95_lo_deg": ev.sigma_ci95[0],
        "sigma_ci95_hi_deg": ev.sigma_ci95[1],
        "n": ev.n,
        "duration_s": ev.duration_s,
    }
    for name, share in ev.bands.items():
        out[f"{name}_band_sigma_deg"] = share.sigma
    if ev.band is not None:
        out["band_sigma_deg"] = ev.band.sigma
    return {k: float(v) for k, v in out.items()}


def run_spectral(inputs: dict, *, case_dir: Path, **_) -> dict[str, float]:
    """σ by the spectral method on a generated or a CSV signal (:func:`analysis.evaluate`)."""
    from analysis.spectral import evaluate

    x, y, fs = _signal(inputs["signal"], case_dir)
    ev = evaluate(x, y, fs, **_evaluate_options(inputs.get("options", {})))
    return _evaluation_quantities(ev)


def run_real_pair(inputs: dict, *, real_data: Path | None = None, **_) -> dict[str, float]:
    """A device log against its reference log from the real data (:func:`analysis.load_pair`)."""
    from analysis.prepare import load_pair
    from analysis.spectral import evaluate_pair

    root = real_data_root(real_data)
    if not root.is_dir():
        raise CaseSkipped(
            "the real third-party logs are not on this machine (set DYNERR_REAL_DATA to "
            "their folder, shared/data/real)"
        )
    dev = _checked_file(root / inputs["device"]["path"], inputs["device"].get("sha256"))
    ref = _checked_file(root / inputs["reference"]["path"], inputs["reference"].get("sha256"))
    options = dict(inputs.get("options", {}))
    pair_kw = {k: options.pop(k) for k in ("quantity",) if k in options}
    pair = load_pair(dev, ref, **pair_kw)
    return _evaluation_quantities(evaluate_pair(pair, **_evaluate_options(options)))


def run_deterministic(inputs: dict, **_) -> dict[str, float]:
    """The amplitude × period table of harmonic runs of a linear device (gain g, lag τ)."""
    from analysis.deterministic import deterministic_table, harmonic_run

    fs = float(inputs["fs_hz"])
    cycles = int(inputs["cycles"])
    gain = float(inputs["device"]["gain"])
    lag = float(inputs["device"]["lag_s"])
    runs = []
    for period in inputs["periods_s"]:
        t = np.arange(round(cycles * float(period) * fs)) / fs
        for amp in inputs["amplitudes_deg"]:
            x = float(amp) * np.sin(2.0 * np.pi * t / float(period))
            y = gain * float(amp) * np.sin(2.0 * np.pi * (t - lag) / float(period))
            runs.append(harmonic_run(t, x, y, period_s=float(period), amplitude_deg=float(amp)))
    table = deterministic_table(
        runs, amplitudes=inputs["amplitudes_deg"], periods=inputs["periods_s"]
    )
    out: dict[str, float] = {"worst_rms_deg": float(table.worst[2])}
    for (amp, period), run in table.cells.items():
        cell = f"[{amp:g},{period:g}]"
        out[f"rms_deg{cell}"] = run.rms_error_deg
        out[f"gain{cell}"] = run.gain
        out[f"phase_lag_deg{cell}"] = run.phase_lag_deg
    return out


def run_budget_monte_carlo(inputs: dict, **_) -> dict[str, float]:
    """The budget's U against a Monte Carlo propagation (JCGM 101) of the reference's errors."""
    from analysis.uncertainty import ReferenceData, monte_carlo_sigma

    kw = dict(inputs)
    reference = ReferenceData(**kw.pop("reference", {}))
    fs = float(kw.pop("fs_hz"))
    if "motion_band_hz" in kw:
        kw["motion_band_hz"] = tuple(kw["motion_band_hz"])
    mc = monte_carlo_sigma(reference=reference, fs=fs, **kw)
    median_u = float(np.median(mc.budgets_U))
    return {
        "process_sigma_deg": mc.process_sigma,
        "half_width_deg": mc.half_width,
        "median_U_deg": median_u,
        "U_over_half_width": median_u / mc.half_width,
        "covered": mc.covered,
    }


def run_coverage(inputs: dict, **_) -> dict[str, float]:
    """Share of N Gaussian AR(1) error records whose 95 % interval of σ holds the process σ.

    The error ``e_k = φ·e_{k−1} + w_k`` (``w`` white, ``σ_w = σ·√(1 − φ²)``, ``e_0 ~ N(0, σ²)``:
    stationary from the first sample) has the process σ exactly; the device is the reference
    motion (a sum of sines) plus ``e``. Any Gaussian generator may be used: the case checks a
    frequency, not numbers.
    """
    from scipy.signal import lfilter

    from analysis.spectral import evaluate

    fs = float(inputs["fs_hz"])
    n = int(inputs["n"])
    sigma = float(inputs["error"]["sigma_deg"])
    phi = float(inputs["error"]["ar1_phi"])
    records = int(inputs["records"])
    options = _evaluate_options(inputs.get("options", {}))
    x = sines(inputs.get("reference", ()), fs, n)
    rng = np.random.default_rng(int(inputs["seed"]))
    hits = 0
    ratio = 0.0
    for _i in range(records):
        w = sigma * math.sqrt(1.0 - phi * phi) * rng.standard_normal(n)
        e0 = sigma * rng.standard_normal()
        e, _state = lfilter([1.0], [1.0, -phi], w, zi=[phi * e0])
        ev = evaluate(x, x + e, fs, **options)
        hits += ev.sigma_ci95[0] <= sigma <= ev.sigma_ci95[1]
        ratio += ev.sigma / sigma
    return {"coverage": hits / records, "mean_sigma_ratio": ratio / records}


RUNNERS: dict[str, Callable[..., dict[str, float]]] = {
    "spectral": run_spectral,
    "real_pair": run_real_pair,
    "deterministic": run_deterministic,
    "budget_monte_carlo": run_budget_monte_carlo,
    "coverage": run_coverage,
}
