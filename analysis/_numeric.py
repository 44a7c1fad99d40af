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


def _betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function :math:`I_x(a, b)`: the continued fraction
    (modified Lentz) on the side where it converges fast; Press et al., *Numerical Recipes*,
    3rd ed., §6.4."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - _betainc(b, a, 1.0 - x)
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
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
        if abs(d * c - 1.0) < 1e-16:
            break
    return math.exp(log_front) * h / a


def t_ppf(q: float, dof: float) -> float:
    """Quantile of Student's t distribution with `dof` degrees of freedom.

    For ``q > 1/2``, t solving :math:`P(T > t) = \\tfrac12 I_{\\nu/(\\nu+t^2)}(\\nu/2, 1/2) = 1 - q`
    (the t CDF through the incomplete beta function, Abramowitz & Stegun 26.7.1) by
    bisection; symmetric for ``q < 1/2``; the normal quantile beyond ν = 10¹². Agrees with
    ``scipy.stats.t.ppf`` to about 1e-9 relative (1e-7 beyond ν = 10⁶, where
    ``lgamma(a + b) − lgamma(b)`` loses digits).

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
    if q < 0.5:
        return -t_ppf(1.0 - q, dof)
    if dof > 1e12:  # t → normal: the difference ~z³/(4ν) is below double precision
        return math.sqrt(2.0) * _erfinv(2.0 * q - 1.0)
    tail = 1.0 - q
    hi = 1.0
    while _t_tail(hi, dof) > tail:
        hi *= 2.0
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if _t_tail(mid, dof) > tail:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _t_tail(t: float, dof: float) -> float:
    """``P(T > t)``, t ≥ 0: ``½ I_{ν/(ν+t²)}(ν/2, ½)``, through ``1 − I_{t²/(ν+t²)}(½, ν/2)``
    where t² ≪ ν (no cancellation in 1 − x)."""
    w = t * t / (dof + t * t)
    if w < 0.5:
        return 0.5 * (1.0 - _betainc(0.5, 0.5 * dof, w))
    return 0.5 * _betainc(0.5 * dof, 0.5, dof / (dof + t * t))
