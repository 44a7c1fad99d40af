"""Static error on N headings and the deviation fit A–E.

Truth: a compass whose reading is ψ + δ(ψ) with known A–E; on N equidistant headings the
least-squares fit equals the discrete Fourier series (A = mean δ, B = (2/N) Σ δ sin ψ, …),
computed here by plain sums as a second method.
"""

import math

import numpy as np
import pytest

from analysis.simulate_typetests import deviating_compass, deviation_deg, static_holds
from analysis.typetests import TypeTestError, deviation_fit, static_error

FS = 10.0
COEF = (0.3, 1.0, -0.5, 0.2, 0.1)


@pytest.mark.parametrize("n", [8, 12, 24])
def test_fit_returns_the_deviation_coefficients(n):
    prog = static_holds(n, hold_s=60.0, start_deg=10.0)
    _, x, y = deviating_compass(prog, FS, coefficients=COEF, noise_deg=0.05, seed=n)
    r = static_error(x, y, FS, preset="iso25862-b")
    assert len(r.headings_deg) == n and r.equidistant
    for name, truth in zip("ABCDE", COEF, strict=True):
        assert r.fit.coefficients_deg[name] == pytest.approx(truth, abs=0.02)
        assert r.fit.U_deg[name] < 0.02
    psi = np.array(r.headings_deg)
    d = deviation_deg(psi, *COEF)
    assert r.static_error_deg == pytest.approx(np.max(np.abs(d)), abs=0.02)


def test_equidistant_fit_equals_the_fourier_sums():
    n = 10
    psi = [36.0 * k + 5.0 for k in range(n)]
    rng = np.random.default_rng(4)
    dev = [float(v) for v in deviation_deg(psi, *COEF) + 0.1 * rng.standard_normal(n)]
    fit = deviation_fit(psi, dev)
    r = [math.radians(p) for p in psi]
    sums = {
        "A": sum(dev) / n,
        "B": 2 / n * sum(d * math.sin(p) for d, p in zip(dev, r, strict=True)),
        "C": 2 / n * sum(d * math.cos(p) for d, p in zip(dev, r, strict=True)),
        "D": 2 / n * sum(d * math.sin(2 * p) for d, p in zip(dev, r, strict=True)),
        "E": 2 / n * sum(d * math.cos(2 * p) for d, p in zip(dev, r, strict=True)),
    }
    for k, v in sums.items():
        assert fit.coefficients_deg[k] == pytest.approx(v, abs=1e-9)


def test_four_headings_give_static_error_but_no_fit():
    prog = static_holds(4, hold_s=60.0)
    _, x, y = deviating_compass(prog, FS, coefficients=(0.2, 0.3, 0.0, 0.0, 0.0))
    r = static_error(x, y, FS, preset="iso22090-2")
    assert r.fit is None
    d = np.array([0.2 + 0.3 * math.sin(math.radians(p)) for p in (0, 90, 180, 270)])
    assert r.errors_deg == pytest.approx(tuple(d), abs=1e-6)
    assert r.static_error_95_deg == pytest.approx(2 * math.sqrt(np.mean(d**2)), abs=1e-6)
    assert r.checks[0].name == "static_error_95" and r.checks[0].limit == 1.0
    assert r.verdict == "pass"


@pytest.mark.parametrize(
    ("preset", "limit", "verdict"),
    [("iso25862-a", 0.5, "fail"), ("iso25862-b", 1.5, "pass"), ("msc116", 1.0, "pass")],
)
def test_class_limits(preset, limit, verdict):
    _, x, y = deviating_compass(static_holds(8), FS, coefficients=(0.0, 0.8, 0, 0, 0))
    r = static_error(x, y, FS, preset=preset)
    assert r.static_error_deg == pytest.approx(0.8, abs=1e-6)
    assert (r.checks[0].limit, r.verdict) == (limit, verdict)
    assert r.checks[0].source.endswith("(draft)") == preset.startswith("iso25862")


def test_too_few_headings_are_refused():
    _, x, y = deviating_compass(static_holds(3), FS, coefficients=COEF)
    with pytest.raises(TypeTestError) as err:
        static_error(x, y, FS)
    assert err.value.code == "too_few_headings"
    with pytest.raises(TypeTestError) as err:
        deviation_fit([0, 90, 180, 270], [0.1, 0.2, 0.3, 0.4])
    assert err.value.code == "too_few_headings"
    with pytest.raises(TypeTestError) as err:  # five headings on one axis: singular
        deviation_fit([0, 180, 0, 180, 0], [0.1, 0.2, 0.3, 0.4, 0.5])
    assert err.value.code == "too_few_headings"


def test_unequal_spacing_is_reported_and_the_fit_still_holds():
    _, x, y = deviating_compass(static_holds(8, hold_s=60.0), FS, coefficients=COEF)
    # cut the hold on 90° out: from mid-slew before it to mid-slew after it
    at = np.flatnonzero(np.abs(x - 90.0) < 1e-9)
    a, b = at[0] - 50, at[-1] + 50
    x, y = np.concatenate([x[:a], x[b:]]), np.concatenate([y[:a], y[b:]])
    r = static_error(x, y, FS)
    assert len(r.headings_deg) == 7 and not r.equidistant
    for k, v in zip("ABCDE", COEF, strict=True):
        assert r.fit.coefficients_deg[k] == pytest.approx(v, abs=1e-6)


def test_uneven_headings_are_refused_where_the_clause_asks_for_equidistant():
    _, x, y = deviating_compass(static_holds(8, hold_s=60.0), FS, coefficients=COEF)
    at = np.flatnonzero(np.abs(x - 90.0) < 1e-9)
    a, b = at[0] - 50, at[-1] + 50
    x, y = np.concatenate([x[:a], x[b:]]), np.concatenate([y[:a], y[b:]])
    with pytest.raises(TypeTestError) as err:
        static_error(x, y, FS, preset="iso22090-2")
    assert err.value.code == "not_equidistant"
    assert len(err.value.params["gaps_deg"]) == 7
