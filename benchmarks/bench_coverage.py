"""Coverage of σ's 95 % interval on Gaussian errors whose process σ is known analytically.

Run: ``.venv/bin/python benchmarks/bench_coverage.py [--records N] [--quick] [--seed S]``

Each case is an error process ε with a closed-form variance (not the sample std), added to a
bench roll motion ``x``; :func:`analysis.spectral.evaluate` is run on ``(x, x + ε)`` of
``--records`` independent records (default 400), and the script prints per case

* ``cover``: the share of records whose ``sigma_ci95`` holds the process σ, with its binomial
  standard error ``√(p(1 − p)/n)`` (target 95 ± 2 %);
* ``width``: the median relative width ``(hi − lo)/σ``, beside ``ideal``, the width the
  χ² interval has with the *true* ν of the estimator (Bartlett's formula on the analytic
  correlation function, ``ν = (Σa)²·R(0)² / Σ_k A(k)·R(k)²`` with ``a_t`` the weights σ̂² puts
  on ``ε_t²`` and ``A`` their autocorrelation), so that a too wide interval shows;
* ``ν med`` (claimed, median) and ``ν true``;
* ``flag``: the share of records with the ``interval_unreliable`` finding.

Processes (fs = 10 Hz), with their variance:

* ``narrow``: AR(2) with poles ``r·e^{±jθ}``, ``r = exp(−ζω₀/fs)``, ``θ = ω_d/fs`` — a roll-like
  resonance, f₀ = 0.1 Hz, ζ = 0.05: ``σ² = (1 − a₂)σ_e² / ((1 + a₂)((1 − a₂)² − a₁²))``;
* ``broad``: AR(1) with a 0.3 s correlation time plus white noise: ``σ_w²/(1 − φ²) + σ_n²``;
* ``drift``: ``narrow`` plus an AR(1) drift of correlation time 15 s (φ = e^{−1/(fs·15 s)});
* ``slow-drift``: ``narrow`` plus an AR(1) drift of 120 s: unresolved by a 5-min record.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis.spectral import evaluate

FS = 10.0


# ------------------------------------------------------------------------- processes


class Ar2:
    """Resonance as AR(2): ``e_t = a1 e_{t−1} + a2 e_{t−2} + σ_e w_t``."""

    def __init__(self, f0, zeta, sigma):
        w0 = 2 * math.pi * f0
        r = math.exp(-zeta * w0 / FS)
        theta = w0 * math.sqrt(1 - zeta**2) / FS
        self.a1, self.a2 = 2 * r * math.cos(theta), -(r**2)
        a1, a2 = self.a1, self.a2
        unit = (1 - a2) / ((1 + a2) * ((1 - a2) ** 2 - a1**2))  # variance for σ_e = 1
        self.var = sigma**2
        self.se = sigma / math.sqrt(unit)
        self.burn = int(20 / (zeta * w0) * FS)

    def acf(self, m):
        rho = np.empty(m + 1)
        rho[0] = 1.0
        rho[1] = self.a1 / (1 - self.a2)
        for k in range(2, m + 1):
            rho[k] = self.a1 * rho[k - 1] + self.a2 * rho[k - 2]
        return self.var * rho

    def draw(self, n, rng):
        w = self.se * rng.standard_normal(n + self.burn)
        return signal.lfilter([1.0], [1.0, -self.a1, -self.a2], w)[self.burn :]


class Ar1:
    """``e_t = φ e_{t−1} + σ_w w_t``, φ = exp(−1/(fs·τ)), started in its stationary law."""

    def __init__(self, tau_s, sigma):
        self.phi = math.exp(-1.0 / (FS * tau_s))
        self.var = sigma**2
        self.sw = sigma * math.sqrt(1 - self.phi**2)

    def acf(self, m):
        return self.var * self.phi ** np.arange(m + 1)

    def draw(self, n, rng):
        w = self.sw * rng.standard_normal(n)
        w[0] = math.sqrt(self.var) * rng.standard_normal()  # exact stationary start
        return signal.lfilter([1.0], [1.0, -self.phi], w)


class White:
    def __init__(self, sigma):
        self.var = sigma**2

    def acf(self, m):
        r = np.zeros(m + 1)
        r[0] = self.var
        return r

    def draw(self, n, rng):
        return math.sqrt(self.var) * rng.standard_normal(n)


class Sum:
    def __init__(self, *parts):
        self.parts = parts
        self.var = sum(p.var for p in parts)

    def acf(self, m):
        return sum(p.acf(m) for p in self.parts)

    def draw(self, n, rng):
        return sum(p.draw(n, rng) for p in self.parts)


CASES = {
    "narrow": Ar2(0.1, 0.05, 0.3),
    "broad": Sum(Ar1(0.3, 0.2), White(0.1)),
    "drift": Sum(Ar2(0.1, 0.05, 0.25), Ar1(15.0, 0.15)),
    "slow-drift": Sum(Ar2(0.1, 0.05, 0.25), Ar1(120.0, 0.15)),
}


def motion(n, rng):
    """Bench roll: 8 random-phase sines in 0.06–0.2 Hz (does not enter ε)."""
    t = np.arange(n) / FS
    x = np.zeros(n)
    for f in np.linspace(0.06, 0.2, 8):
        x += 1.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return x


# ------------------------------------------------------------------------- true ν


def estimator_weights(n, method, nperseg):
    """``a_t`` with ``σ̂² ≈ Σ a_t ε_t²`` (Σ a = 1): 1/N for BT, Hann² of the segments for Welch."""
    if method == "blackman-tukey":
        return np.full(n, 1.0 / n)
    win = signal.get_window("hann", nperseg) ** 2
    step = nperseg - nperseg // 2
    a = np.zeros(n)
    starts = range(0, n - nperseg + 1, step)
    for s in starts:
        a[s : s + nperseg] += win
    return a / a.sum()


def true_dof(proc, a):
    """Bartlett: ``Var(Σ a ε²) = 2 Σ_k A(k) R(k)²``, ν = 2 E² / Var."""
    n = a.size
    r = proc.acf(n - 1)
    nfft = 1 << (2 * n - 1).bit_length()
    fa = np.fft.rfft(a, nfft)
    big_a = np.fft.irfft(np.abs(fa) ** 2, nfft)[:n]  # A(k) = Σ_t a_t a_{t+k}
    denom = big_a[0] * r[0] ** 2 + 2 * np.sum(big_a[1:] * r[1:] ** 2)
    return (a.sum() * r[0]) ** 2 / denom


def chi2_width(nu):
    from scipy.stats import chi2

    return math.sqrt(nu / chi2.ppf(0.025, nu)) - math.sqrt(nu / chi2.ppf(0.975, nu))


# ------------------------------------------------------------------------- run


def run_case(name, duration_s, method, records, seed):
    proc = CASES[name]
    n = int(duration_s * FS)
    s_true = math.sqrt(proc.var)
    rng = np.random.default_rng(seed)
    hits, widths, nus, flags, sig = 0, [], [], 0, []
    nperseg = None
    for _ in range(records):
        x = motion(n, rng)
        ev = evaluate(x, x + proc.draw(n, rng), FS, method=method)
        nperseg = ev.nperseg
        lo, hi = ev.sigma_ci95
        hits += lo <= s_true <= hi
        widths.append((hi - lo) / s_true)
        nus.append(ev.dof_sigma)
        sig.append(ev.sigma / s_true)
        flags += any(d["code"] == "interval_unreliable" for d in ev.finding_details)
    p = hits / records
    nu_true = true_dof(proc, estimator_weights(n, method, nperseg))
    return {
        "case": name,
        "T": f"{duration_s / 60:.0f} min",
        "method": "bt" if method == "blackman-tukey" else "welch",
        "cover": p,
        "se": math.sqrt(p * (1 - p) / records),
        "width": float(np.median(widths)),
        "ideal": chi2_width(nu_true),
        "nu": float(np.median(nus)),
        "nu_true": nu_true,
        "bias": float(np.mean(sig)) - 1.0,
        "flag": flags / records,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=400, help="records per case (default 400)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 40 records, 5 min only")
    ap.add_argument("--seed", type=int, default=20250)
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    args = ap.parse_args(argv)
    records = 40 if args.quick else args.records
    durations = (300.0,) if args.quick else (300.0, 900.0)
    head = (
        f"{'case':<11} {'T':>6} {'method':<6} {'cover %':>8} {'± se':>6} {'width':>6} "
        f"{'ideal':>6} {'ν med':>7} {'ν true':>7} {'σ bias':>7} {'flag %':>6}"
    )
    print(f"{records} records per case, fs = {FS:g} Hz, target coverage 95 ± 2 %")
    print(head)
    print("-" * len(head))
    t0 = time.perf_counter()
    for i, name in enumerate(args.cases.split(",")):
        for j, dur in enumerate(durations):
            for k, method in enumerate(("blackman-tukey", "welch")):
                r = run_case(name, dur, method, records, args.seed + 100 * i + 10 * j + k)
                print(
                    f"{r['case']:<11} {r['T']:>6} {r['method']:<6} {100 * r['cover']:>8.1f} "
                    f"{100 * r['se']:>6.1f} {r['width']:>6.3f} {r['ideal']:>6.3f} "
                    f"{r['nu']:>7.1f} {r['nu_true']:>7.1f} {100 * r['bias']:>+6.1f}% "
                    f"{100 * r['flag']:>6.0f}",
                    flush=True,
                )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
