"""Angles in degrees: the one wrap of a heading difference into (−180°, 180°].

The method's heading error ``ε = y − x`` is the difference taken the short way round; the
boundary convention is the half-open interval (−180°, 180°]: a difference of exactly ±180°
(or ±540°, …) is +180°. :func:`analysis.prepare.wrap_deg` is the public name; the spectral
and deterministic methods, the simulator and the motion statistics use this definition.
"""

from __future__ import annotations

from typing import overload

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["wrap_deg"]


@overload
def wrap_deg(angle: float) -> float: ...
@overload
def wrap_deg(angle: ArrayLike) -> np.ndarray: ...


def wrap_deg(angle: ArrayLike) -> float | np.ndarray:
    """Wrap angles into (−180°, 180°].

    Parameters
    ----------
    angle : float or array_like
        Angles, deg.

    Returns
    -------
    float or ndarray
        :math:`w = 180 - ((180 - a) \\bmod 360)`, congruent to `a` modulo 360 and in
        (−180, 180]; the method's heading error :math:`\\varepsilon = y - x` is taken this
        way (Gryazin & Belova 2025). NaN stays NaN. A float for a scalar input.

    Notes
    -----
    ``np.mod`` of a tiny negative number rounds to 360.0 (``a`` a hair above 180°), which the
    formula alone would turn into −180°; such values are moved to +180°. Elsewhere the result
    is the formula's, to the bit.

    Examples
    --------
    A device at 1° against a reference at 359° (across north) is 2° off, not −358°:

    >>> wrap_deg(1.0 - 359.0)
    2.0
    >>> wrap_deg(-180.0)
    180.0
    >>> wrap_deg([190.0, -190.0]).tolist()
    [-170.0, 170.0]
    """
    a = np.asarray(angle, dtype=float)
    w = 180.0 - np.mod(180.0 - a, 360.0)
    # np.mod of a tiny negative number rounds to 360.0, which would give -180.
    w = np.where(w <= -180.0, w + 360.0, w)
    return float(w) if w.ndim == 0 else w
