"""The software that computed a result, recorded with it (and covered by its content hash).

A σ is reproducible only with the numerics that made it: the analysis package's version and
the numpy and scipy it ran on (their FFT, windows and linear algebra), and the Python.
"""

from __future__ import annotations

import platform
from functools import cache

__all__ = ["software_versions"]


@cache
def software_versions() -> dict[str, str]:
    """``{"analysis", "numpy", "scipy", "python"}`` version strings of this process."""
    import numpy
    import scipy

    import analysis

    return {
        "analysis": analysis.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }
