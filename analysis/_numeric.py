"""Small numeric helpers that spare the command line the import of scipy.fft/scipy.special.

``import scipy.fft`` pulls in scipy's array-API layer (numpy.f2py, numpy.testing,
scipy.special): about a quarter of a second before any work, as much as reading a
900 000-row CSV. numpy's FFT is the same pocketfft (the transforms are bitwise equal), so
the Blackman–Tukey path needs only the two functions below.
"""

from __future__ import annotations

import functools
import math

__all__ = ["chi2_ppf", "next_fast_len", "t_ppf"]


@functools.lru_cache(maxsize=256)
def next_fast_len(n: int) -> int:
    """The smallest 5-smooth integer ``2^a 3^b 5^c >= n``: a fast real FFT length.

    What ``scipy.fft.next_fast_len(n, real=True)`` returns (pocketfft's real transforms are
    fastest for lengths with prime factors 2, 3 and 5 only).

    Parameters
    ----------
    n : int
        Minimum length, ≥ 1.

    Returns
    -------
    int
    """
    n = int(n)
    if n <= 6:
        return max(n, 1)
    best = 1 << (n - 1).bit_length()  # the power of two, an upper bound
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35 << max(0, (-(-n // p35) - 1).bit_length())  # p35 · 2^k ≥ n, k least
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def _gammainc_lower(a: float, x: float) -> float:
    """Regularised lower incomplete gamma function :math:`P(a, x)`.

    Series :math:`P = e^{-x} x^a / \\Gamma(a+1) \\sum_k x^k / ((a+1)\\cdots(a+k))` for
    :math:`x < a + 1`, else :math:`1 - Q` with Q from the Legendre continued fraction
    (modified Lentz); Press et al., *Numerical Recipes*, 3rd ed., §6.2.
    """
    if x <= 0.0:
        return 0.0
    log_front = _log_front(a, x)
    terms = 10_000 + int(60.0 * math.sqrt(a))  # near x = a both need ~√a terms
    if x < a + 1.0:
        term = total = 1.0 / a
        ap = a
        for _ in range(terms):
            ap += 1.0
            term *= x / ap
            total += term
            if abs(term) < abs(total) * 1e-17:
                break
        return min(1.0, total * math.exp(log_front))
    tiny = 1e-300
    b = x + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, terms):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return max(0.0, 1.0 - math.exp(log_front) * h)


def _log_front(a: float, x: float) -> float:
    """``a ln x − x − ln Γ(a)`` without the cancellation of large terms: for a ≥ 20,
    with x = a(1 + e) and Stirling's series,
    ``a (ln(1+e) − e) + ½ ln a − ½ ln 2π − (1/(12a) − 1/(360a³) + 1/(1260a⁵) − 1/(1680a⁷))``.
    """
    if a < 20.0:
        return a * math.log(x) - x - math.lgamma(a)
    e = (x - a) / a
    corr = 1.0 / (12.0 * a) - 1.0 / (360.0 * a**3) + 1.0 / (1260.0 * a**5) - 1.0 / (1680.0 * a**7)
    return a * (math.log1p(e) - e) + 0.5 * math.log(a) - 0.5 * math.log(2.0 * math.pi) - corr


def chi2_ppf(q: float, dof: float) -> float:
    """Quantile of the χ² distribution with `dof` degrees of freedom.

    Solves :math:`P(\\nu/2, x/2) = q` for x by Newton's method on the regularised
    incomplete gamma function, from the Wilson–Hilferty start
    :math:`x_0 = \\nu (1 - 2/(9\\nu) + z \\sqrt{2/(9\\nu)})^3`; agrees with
    ``scipy.stats.chi2.ppf`` to about 1e-12 relative.

    Parameters
    ----------
    q : float
        Probability, 0 < q < 1.
    dof : float
        Degrees of freedom ν > 0 (need not be an integer).

    Returns
    -------
    float
    """
    if not (0.0 < q < 1.0 and dof > 0.0):
        return float("nan")
    a = 0.5 * dof
    z = math.sqrt(2.0) * _erfinv(2.0 * q - 1.0)
    c = 2.0 / (9.0 * dof)
    x = dof * max(1.0 - c + z * math.sqrt(c), 0.05) ** 3
    for _ in range(100):
        f = _gammainc_lower(a, 0.5 * x) - q
        # dP/dx = (x/2)^(a-1) e^(-x/2) / (2 Γ(a))
        dens = math.exp(_log_front(a, 0.5 * x)) / x
        if dens <= 0.0:
            break
        step = f / dens
        x_new = x - step
        if x_new <= 0.0:
            x_new = 0.5 * x
        if abs(x_new - x) <= 1e-15 * x:
            return x_new
        x = x_new
    return x


def _erfinv(y: float) -> float:
    """Inverse error function (Giles' single-precision start, then two Newton steps)."""
    w = -math.log((1.0 - y) * (1.0 + y))
    if w < 5.0:
        w -= 2.5
        p = 2.81022636e-08
        for c in (
            3.43273939e-07,
            -3.5233877e-06,
            -4.39150654e-06,
            0.00021858087,
            -0.00125372503,
            -0.00417768164,
            0.246640727,
            1.50140941,
        ):
            p = c + p * w
    else:
        w = math.sqrt(w) - 3.0
        p = -0.000200214257
        for c in (
            0.000100950558,
            0.00134934322,
            -0.00367342844,
            0.00573950773,
            -0.0076224613,
            0.00943887047,
            1.00167406,
            2.83297682,
        ):
            p = c + p * w
    x = p * y
    for _ in range(2):
        x -= (math.erf(x) - y) / (2.0 / math.sqrt(math.pi) * math.exp(-x * x))
    return x


def _beta_cf(a: float, b: float, x: float) -> float:
    """The continued fraction of the regularised incomplete beta function (modified Lentz),
    ``I_x(a, b) = x^a (1 − x)^b / (a·B(a, b)) · cf``, for ``x < (a + 1)/(a + b + 2)`` where it
    converges fast; Press et al., *Numerical Recipes*, 3rd ed., §6.4. Stops when a step changes
    the value by at most a rounding (two units in the last place)."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (tiny if abs(d) < tiny else d)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        for num in (
            m * (b - m) * x / ((a + m2 - 1.0) * (a + m2)),
            -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0)),
        ):
            d = 1.0 + num * d
            d = 1.0 / (tiny if abs(d) < tiny else d)
            c = 1.0 + num / c
            c = tiny if abs(c) < tiny else c
            h *= d * c
        if abs(d * c - 1.0) <= 4.5e-16:
            break
    return h


def _lgamma_half_ratio(b: float) -> float:
    """``ln Γ(b + ½) − ln Γ(b)``, b > 0, to full precision at any b.

    Below b = 15 the difference of ``math.lgamma``; above, the asymptotic series
    ``½ ln b − 1/(8b) + 1/(192b³) − 1/(640b⁵) + 17/(14336b⁷) − 31/(18432b⁹)`` (the terms
    ``(−1)^n (B_n(½) − B_n)/(n(n − 1) b^{n−1})`` of ``ln Γ(b + a) − ln Γ(b)``, Abramowitz &
    Stegun 6.1.40 with ``B_n(½) = −(1 − 2^{1−n}) B_n``; the next term is below 10⁻¹⁵ at
    b = 15), where the difference of two lgamma values near ``b ln b`` would lose
    ``log₁₀(b ln b)`` digits (6 at ν = 10⁶).
    """
    if b < 15.0:
        return math.lgamma(b + 0.5) - math.lgamma(b)
    z = 1.0 / b
    z2 = z * z
    series = 1.0 / 8.0 - z2 * (
        1.0 / 192.0 - z2 * (1.0 / 640.0 - z2 * (17.0 / 14336.0 - z2 * (31.0 / 18432.0)))
    )
    return 0.5 * math.log(b) - z * series


_LN_PI = math.log(math.pi)
_LN_HUGE = 709.0  # ln of about the largest double
_LN_FAR = 345.0  # ln 1e150: beyond, t² would overflow and the tail is its asymptote
#: From here on :func:`t_ppf` is the Cornish–Fisher expansion itself.
_T_EXPANSION_DOF = 1e5


def _norm_isf(p: float) -> float:
    """z with ``P(Z > z) = p`` for 0 < p ≤ ½, full relative precision in the tail: from the
    inverse error function (``1 − 2p`` exact for p ≥ ¼) or the tail asymptote
    ``z² ≈ −2 ln p − ln(−2 ln p) − ln 2π``, then Newton on ``ln(½ erfc(z/√2)) = ln p``."""
    if p >= 0.25:
        return math.sqrt(2.0) * _erfinv(1.0 - 2.0 * p)
    ln_p = math.log(p)
    a = -2.0 * ln_p
    z = math.sqrt(max(a - math.log(a) - math.log(2.0 * math.pi), 0.5))
    for _ in range(20):
        sf = 0.5 * math.erfc(z / math.sqrt(2.0))
        if not sf > 0.0:
            break
        # d ln sf / dz = −φ(z)/sf
        dens = math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
        step = (math.log(sf) - ln_p) * sf / dens
        z += step
        if abs(step) <= 1e-15 * z:
            break
    return z


def _t_parts(t: float, dof: float) -> tuple[float, float, float, float]:
    """``(C, T, ln T, ln(2 f(t) t))`` for t > 0: ``C = P(|T| < t)``, ``T = P(|T| > t)``.

    ``C = I_w(½, ν/2)`` and ``T = I_{1−w}(ν/2, ½)`` with ``w = t²/(ν + t²)`` (Abramowitz &
    Stegun 26.7.1); both share the factor ``F = w^½ (1 − w)^{ν/2}/B(½, ν/2)``, which is
    ``f(t)·t`` (f the t density), taken in logarithms from ``ln t``, ``log1p(t²/ν)`` and
    :func:`_lgamma_half_ratio` so that nothing cancels at large ν or large t. The continued
    fraction is taken on the side where it converges (:func:`_beta_cf`); the quantity it gives
    (C near the centre, T in the tail) has full relative precision, the other is one minus it.
    """
    b = 0.5 * dof
    tt = t * t
    r = tt / dof
    ln_f = (
        _lgamma_half_ratio(b)
        - 0.5 * _LN_PI
        + math.log(t)
        - 0.5 * math.log(dof)
        - (b + 0.5) * math.log1p(r)
    )
    front = math.exp(ln_f)
    if tt / (dof + tt) < 1.5 / (b + 2.5):
        c = 2.0 * front * _beta_cf(0.5, b, tt / (dof + tt))
        return c, 1.0 - c, math.log1p(-c), ln_f + math.log(2.0)
    cf = _beta_cf(b, 0.5, dof / (dof + tt))
    tail = front * cf / b
    return 1.0 - tail, tail, ln_f + math.log(cf / b), ln_f + math.log(2.0)


def _cornish_fisher(z: float, dof: float) -> float:
    """The t quantile from the normal one, ``z + g₁/ν + g₂/ν² + g₃/ν³ + g₄/ν⁴``
    (Abramowitz & Stegun 26.7.5): the starting point of :func:`t_ppf`'s Newton iteration, and
    the quantile itself from ν = 10⁵ on."""
    z2 = z * z
    g1 = (z2 + 1.0) * z / 4.0
    g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0
    g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0
    g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0
    v = 1.0 / dof
    return z + v * (g1 + v * (g2 + v * (g3 + v * g4)))


def t_ppf(q: float, dof: float) -> float:
    """Quantile of Student's t distribution with `dof` degrees of freedom.

    Newton's method on the t CDF (:func:`_t_parts`, the incomplete beta function of
    Abramowitz & Stegun 26.7.1 by its continued fraction): near the centre
    (``0.25 ≤ q ≤ 0.75``) on ``P(|T| < t) = |2q − 1|`` in t, in the tails on
    ``ln P(|T| > t) = ln 2·min(q, 1 − q)`` in ``ln t`` (where a heavy tail ``∝ t^{−ν}`` is a
    straight line), from the Cornish–Fisher expansion or, when that is larger, the tail's
    bound ``P(|T| > t) ≤ A·t^{−ν}``; a step that would leave the bracket the iterates have
    found is a bisection instead. Both targets are exact in floating point (``1 − q``,
    ``2q − 1`` for q on the side they are taken), so nothing is lost to ``1 − q`` near the
    centre or ``1 − P`` in the tails. Two to seven CDF evaluations (the bisection this
    replaces took some sixty), some 20–150 µs. From ν = 10⁵ on, where the continued fraction
    rounds to some ν·ε relative, the Cornish–Fisher expansion itself, whose terms there fall
    by ~z²/ν each. Agrees with ``scipy.stats.t.ppf`` to 1e-10 relative for ν ∈ [0.5, 10⁶] and
    q ∈ [10⁻⁶, 0.49] ∪ [0.51, 1 − 10⁻⁶], and with the analytic truths (ν = 1 and 2 in
    closed form, the CDF's Taylor series near the centre, where scipy's own inverse loses up
    to 4·10⁻⁴ at ν = 4) to 1e-12 (``tests/analysis/test_numeric.py``); accurate down to
    ``min(q, 1 − q)`` = 10⁻³⁰⁰.

    Parameters
    ----------
    q : float
        Probability, 0 < q < 1.
    dof : float
        Degrees of freedom ν > 0 (need not be an integer).

    Returns
    -------
    float
    """
    if not (0.0 < q < 1.0 and dof > 0.0):
        return float("nan")
    if q == 0.5:
        return 0.0
    sign = 1.0 if q > 0.5 else -1.0
    p = 1.0 - q if q > 0.5 else q  # the tail, exact (Sterbenz)
    if dof >= _T_EXPANSION_DOF:
        # the CDF's continued fraction rounds to some ν·ε relative here, while the
        # expansion's terms fall by ~z²/ν each
        return sign * _cornish_fisher(_norm_isf(p), dof)
    if p >= 0.25:
        return sign * _t_central(abs(2.0 * q - 1.0), dof)
    return sign * _t_upper(2.0 * p, dof)


def _t_central(s: float, dof: float) -> float:
    """t > 0 with ``P(|T| < t) = s`` (s ≤ ½): Newton in t. C is concave in t, so after the first
    step the iterates rise to the root from below."""
    t = _cornish_fisher(math.sqrt(2.0) * _erfinv(s), dof) if dof >= 1.0 else 0.0
    if not t > 0.0:
        # C(t) ≤ 2 f(0) t: s/(2 f(0)) is below the root
        b = 0.5 * dof
        t = s / (2.0 * math.exp(_lgamma_half_ratio(b) - 0.5 * _LN_PI - 0.5 * math.log(dof)))
    lo, hi = 0.0, math.inf
    last = math.inf
    for _ in range(100):
        c, _tail, _ln_tail, ln_2ft = _t_parts(t, dof)
        if c == s:
            return t
        if c < s:
            lo = t
        else:
            hi = t
        new = t - (c - s) * t / math.exp(ln_2ft)  # C'(t) = 2f(t) = e^{ln 2ft}/t
        step = abs(new - t)
        if _converged(step, last, t):
            return new
        last = step
        if not lo < new < hi:
            new = 2.0 * t if hi == math.inf else 0.5 * (lo + hi)
        t = new
    return t


def _t_upper(tau: float, dof: float) -> float:
    """t > 0 with ``P(|T| > t) = tau`` (tau < ½): Newton in ``u = ln t`` on ``ln P(|T| > t)``."""
    b = 0.5 * dof
    ln_tau = math.log(tau)
    # P(|T| > t) ≤ A t^{−ν}, ln A = ln 2 + ln Γ(b+½) − ln Γ(b) − ½ ln π + (ν/2 − 1) ln ν: an
    # upper bound of the root; the Cornish–Fisher value where it is smaller
    u_bound = (
        math.log(2.0)
        + _lgamma_half_ratio(b)
        - 0.5 * _LN_PI
        + (0.5 * dof - 1.0) * math.log(dof)
        - ln_tau
    ) / dof
    if u_bound > _LN_FAR:
        # t² ≫ ν²: P(|T| > t) = A t^{−ν}(1 + O(ν²/t²)) to the last digit, the bound is the root
        return math.exp(u_bound) if u_bound < _LN_HUGE else math.inf
    u = u_bound
    if dof >= 1.0:
        t_cf = _cornish_fisher(_norm_isf(0.5 * tau), dof)
        if t_cf > 0.0 and math.log(t_cf) < u:
            u = math.log(t_cf)
    lo, hi = -math.inf, u_bound
    last = math.inf
    for _ in range(100):
        t = math.exp(u)
        _c, tail, ln_tail, ln_2ft = _t_parts(t, dof)
        g = ln_tail - ln_tau
        if g == 0.0:
            return t
        if g > 0.0:
            lo = u
        else:
            hi = min(hi, u)
        # d ln T/d ln t = −2 f(t) t / T
        new = u + g * tail / math.exp(ln_2ft)
        step = abs(new - u)
        if _converged(step, last, max(1.0, abs(u))):
            return math.exp(new)
        last = step
        if not lo < new < hi:
            new = 0.5 * (lo + hi) if lo > -math.inf else hi - 1.0
        u = new
    return math.exp(u)


def _converged(step: float, last: float, scale: float) -> bool:
    """A Newton step this small ends the iteration: below 1e-13 of `scale` (the error after
    it is about its square), or below 1e-9 of it and no longer halving — the CDF's own
    rounding (some b·ε relative at ν = 2b) is then what moves the iterate."""
    return step <= 1e-13 * scale or (step <= 1e-9 * scale and step > 0.5 * last)
