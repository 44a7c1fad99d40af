"""The names of the spectral estimators: one definition for the library, the CLI and the web app.

``ESTIMATORS`` are the canonical names a result carries (``Evaluation.method``) and the web app
stores; ``ESTIMATOR_ALIASES`` the short names accepted on input (the CLI's ``--method bt``);
:func:`method_name` maps either to the canonical name; ``ESTIMATOR_WINDOWS`` the windows each
estimator takes (``analysis._engine`` holds their constants). Pure Python, so that the command
line's ``--help`` imports neither numpy nor the engine.
"""

from __future__ import annotations

from analysis.errors import AnalysisError

__all__ = [
    "BLACKMAN_TUKEY",
    "DEFAULT_ESTIMATOR",
    "ESTIMATORS",
    "ESTIMATOR_ALIASES",
    "ESTIMATOR_WINDOWS",
    "LAG_WINDOW_NAMES",
    "SEGMENT_WINDOWS",
    "WELCH",
    "method_name",
]

#: Blackman–Tukey: formula 2 on the correlation functions, a lag window, formula 1.
BLACKMAN_TUKEY = "blackman-tukey"
#: Welch: segment-averaged auto- and cross-spectra.
WELCH = "welch"
#: The canonical names, the default first.
ESTIMATORS: tuple[str, ...] = (BLACKMAN_TUKEY, WELCH)
DEFAULT_ESTIMATOR = BLACKMAN_TUKEY
#: Accepted short names → canonical name.
ESTIMATOR_ALIASES: dict[str, str] = {"bt": BLACKMAN_TUKEY}
#: Blackman–Tukey's lag windows, the default first (``∫w²`` of each: ``analysis._engine``).
LAG_WINDOW_NAMES: tuple[str, ...] = ("parzen", "tukey-hanning", "bartlett")
#: Welch's segment window (the only one).
SEGMENT_WINDOWS: tuple[str, ...] = ("hann",)
#: The windows each estimator takes, its default first.
ESTIMATOR_WINDOWS: dict[str, tuple[str, ...]] = {
    BLACKMAN_TUKEY: LAG_WINDOW_NAMES,
    WELCH: SEGMENT_WINDOWS,
}


def method_name(method: str) -> str:
    """The canonical estimator name of `method`.

    Parameters
    ----------
    method : str
        A canonical name or an alias, in any case; ``_`` is read as ``-``
        (``"Blackman_Tukey"``, ``"bt"``, ``"welch"``).

    Returns
    -------
    str
        One of :data:`ESTIMATORS`.

    Raises
    ------
    AnalysisError
        Neither a canonical name nor an alias.

    Examples
    --------
    >>> method_name("BT")
    'blackman-tukey'
    """
    key = str(method).lower().replace("_", "-")
    key = ESTIMATOR_ALIASES.get(key, key)
    if key in ESTIMATORS:
        return key
    accepted = [
        repr(n)
        for name in ESTIMATORS
        for n in (name, *(a for a, c in ESTIMATOR_ALIASES.items() if c == name))
    ]
    expected = ", ".join(accepted[:-1]) + " or " + accepted[-1]
    raise AnalysisError(f"unknown method {method!r} (expected {expected})")
