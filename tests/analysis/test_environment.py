"""Environmental columns of a log are found by name and summarised over finite samples."""

from types import SimpleNamespace

import numpy as np

from analysis.environment import environment_from_channels


def _ch(values):
    return SimpleNamespace(values=np.asarray(values, dtype=float))


def test_columns_are_found_by_name_and_summarised():
    got = environment_from_channels(
        {
            "reference": _ch([0, 1]),
            "Temperature_C": _ch([20.0, 21.0, np.nan, 23.0]),
            "rh_pct": _ch([40.0, 50.0]),
            "other": _ch([1.0]),
        }
    )
    t = got["temperature"]
    # truth: mean/min/max of the finite samples by hand: (20 + 21 + 23) / 3
    assert t.column == "Temperature_C" and (t.n, t.n_missing) == (3, 1)
    assert abs(t.mean - 64.0 / 3.0) < 1e-12 and (t.min, t.max) == (20.0, 23.0)
    assert got["humidity"].mean == 45.0
    assert "supply_voltage" not in got


def test_a_column_without_finite_samples_is_left_out():
    assert environment_from_channels({"supply_v": _ch([np.nan, np.inf])}) == {}
