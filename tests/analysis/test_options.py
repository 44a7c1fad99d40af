"""``analysis.options.AnalysisOptions``: the one check of a run's analysis options.

The round trip is the contract with what is stored: a run's ``params`` read through the options
and written back is the same object, key for key and type for type (its result's
``content_sha256`` hashes it). Each refusal has its code and names its option; the command line
refuses with the same error the web app words.
"""

from __future__ import annotations

import gzip
import itertools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import main
from analysis.errors import OptionError
from analysis.estimators import ESTIMATOR_WINDOWS, ESTIMATORS
from analysis.options import PARAM_KEYS, AnalysisOptions
from analysis.spectral import check_options, evaluate

ROOT = Path(__file__).resolve().parents[2]
DUMP = ROOT / "tests" / "fixtures" / "db_before_contexts.sql.gz"


def _same(a: dict, b: dict) -> bool:
    """Equal as the result hash sees them (canonical JSON: 60 and 60.0 differ)."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _round_trip(params: dict) -> dict:
    return AnalysisOptions.from_params(params).to_params()


# ---- the round trip --------------------------------------------------------------------------

#: Accepted values of each key (absent is one more choice); ints stay ints.
VALUES: dict[str, list] = {
    "estimator": ["blackman-tukey", "welch"],
    "max_lag_s": [12.0, 60, None],
    "resolution_hz": [0.05, None],
    "nperseg": [256, 64.0, None],
    "band": [[0.05, 2.0], [0.0, 1.5], None],
    "detrend": ["constant", "linear", None],
    "window": ["parzen", "tukey-hanning", "bartlett", "hann", None],
    "compensate_latency": [True, False, None],
    "max_gap_s": [5.0, 2, None],
    "on_gap": ["split"],
    "time_col": ["t"],
    "reference_col": ["Roll (deg)"],
    "device_col": ["дифферент"],
}
_ABSENT = object()


def _refusal_by_rule(p: dict) -> str | None:
    """Which code the rules of the method give accepted values that contradict each other."""
    method = p.get("estimator") or "blackman-tukey"
    if p.get("window") is not None and p["window"] not in ESTIMATOR_WINDOWS[method]:
        return "unknown_window"
    if p.get("max_lag_s") is not None and method != "blackman-tukey":
        return "option_conflict"
    if p.get("nperseg") is not None and method != "welch":
        return "option_conflict"
    if p.get("resolution_hz") is not None and (
        p.get("max_lag_s") is not None or p.get("nperseg") is not None
    ):
        return "option_conflict"
    return None


def _combinations():
    """Every pair of keys with every pair of their values, and the product of the estimator's
    options (estimator × max_lag_s × resolution_hz × nperseg × window)."""
    seen = set()
    keys = list(VALUES)
    for a, b in itertools.combinations(keys, 2):
        for va, vb in itertools.product([_ABSENT, *VALUES[a]], [_ABSENT, *VALUES[b]]):
            p = {k: v for k, v in ((a, va), (b, vb)) if v is not _ABSENT}
            yield p
    engine = ["estimator", "max_lag_s", "resolution_hz", "nperseg", "window"]
    for combo in itertools.product(*([_ABSENT, *VALUES[k]] for k in engine)):
        p = {k: v for k, v in zip(engine, combo, strict=True) if v is not _ABSENT}
        key = json.dumps(p, sort_keys=True)
        if key not in seen:
            seen.add(key)
            yield p


def test_every_accepted_combination_comes_back_key_for_key_and_type_for_type():
    accepted = refused = 0
    for p in _combinations():
        rule = _refusal_by_rule(p)
        if rule is None:
            back = _round_trip(p)
            assert back == p and _same(back, p), p
            accepted += 1
        else:
            with pytest.raises(OptionError) as info:
                AnalysisOptions.from_params(p)
            assert info.value.code == rule, p
            refused += 1
    # the combinations are many and both kinds occur (the rule is not vacuous)
    assert accepted > 1000 and refused > 100


def test_absent_keys_stay_absent_and_no_default_is_added():
    assert _round_trip({}) == {}
    assert AnalysisOptions.from_params(None).to_params() == {}
    assert AnalysisOptions().method == "blackman-tukey"  # the engine's default, not stored
    assert _round_trip({"compensate_latency": False}) == {"compensate_latency": False}


def _stored_params(table: str) -> list[dict]:
    """The ``params`` column of `table`'s rows in the dump of a database made by the earlier
    code (tests/fixtures: runs, sea trials)."""
    text = gzip.decompress(DUMP.read_bytes()).decode()
    create = re.search(rf"CREATE TABLE public\.{table} \((.*?)\n\);", text, re.S)
    assert create is not None
    columns = [line.split()[0] for line in create.group(1).strip().splitlines()]
    at = columns.index("params")
    token = re.compile(r"'((?:[^']|'')*)'|(NULL|true|false|-?[0-9][0-9.e+:-]*)")
    out = []
    for row in re.findall(rf"^INSERT INTO public\.{table} VALUES \((.*)\);$", text, re.M):
        values = [m.group(1) if m.group(1) is not None else m.group(2) for m in token.finditer(row)]
        out.append(json.loads(values[at].replace("''", "'")))
    return out


@pytest.mark.parametrize("table", ["benchruns_benchrun", "references_seatrialreference"])
def test_the_params_a_database_holds_come_back_unchanged(table):
    stored = _stored_params(table)
    assert stored  # the dump holds rows of both
    for p in stored:
        assert _same(_round_trip(p), p), p
    if table == "references_seatrialreference":  # a trial states both, False included
        assert {"estimator": "blackman-tukey", "compensate_latency": False} in stored


def test_null_options_come_back_as_null_and_dropped_ones_are_dropped():
    p = {"estimator": "welch", "band": None, "nperseg": None, "compensate_latency": None}
    assert _same(_round_trip(p), p)
    opts = AnalysisOptions.from_params(p)
    assert opts.band is None and opts.null_keys == {"band", "nperseg", "compensate_latency"}
    # a blank column choice and on_gap "refuse" (the default) were never stored
    assert _round_trip({"time_col": "  ", "device_col": None, "on_gap": "refuse"}) == {}
    assert _round_trip({"on_gap": None, "reference_col": " Pitch "}) == {"reference_col": "Pitch"}


def test_the_band_is_kept_as_two_floats():
    assert _round_trip({"band": (0, 2)}) == {"band": [0.0, 2.0]}
    assert _round_trip({"band": ["0.05", "1.5"]}) == {"band": [0.05, 1.5]}
    assert AnalysisOptions(band=(0, 1)).band == (0.0, 1.0)


def test_with_estimator_states_the_default_once():
    opts = AnalysisOptions.from_params({"max_lag_s": 30})
    assert opts.with_estimator().to_params() == {"estimator": "blackman-tukey", "max_lag_s": 30}
    welch = AnalysisOptions(estimator="welch")
    assert welch.with_estimator() is welch


# ---- what the options give the engine --------------------------------------------------------


def test_the_engine_reader_and_pair_options():
    opts = AnalysisOptions.from_params(
        {
            "estimator": "blackman-tukey",
            "max_lag_s": 12.5,
            "band": [0.1, 2],
            "detrend": "linear",
            "window": "bartlett",
            "compensate_latency": True,
            "max_gap_s": 3,
            "on_gap": "split",
            "time_col": "t",
        }
    )
    assert opts.engine_kwargs() == {
        "method": "blackman-tukey",
        "max_lag_s": 12.5,
        "detrend": "linear",
        "window": "bartlett",
        "band": (0.1, 2.0),
    }
    assert opts.pair_kwargs() == {
        "on_gap": "split",
        "compensate_latency": True,
        "detrend": "linear",
    }
    assert opts.read_kwargs() == {"max_gap_s": 3, "time_col": "t"}
    assert opts.read_kwargs(columns=False) == {"max_gap_s": 3}
    bare = AnalysisOptions()
    assert bare.engine_kwargs() == {"method": "blackman-tukey"}
    assert bare.pair_kwargs() == {} and bare.read_kwargs() == {}
    assert AnalysisOptions(compensate_latency=False).pair_kwargs() == {}


def test_engine_kwargs_give_what_evaluate_computes_with():
    rng = np.random.default_rng(3)
    fs = 10.0
    t = np.arange(6000) / fs
    x = 5 * np.sin(2 * np.pi * 0.1 * t)
    y = x + 0.1 * rng.standard_normal(t.size)
    opts = AnalysisOptions.from_params({"estimator": "welch", "nperseg": 512, "band": [0.05, 1]})
    ev = evaluate(x, y, fs, **opts.engine_kwargs())
    assert (ev.method, ev.nperseg) == ("welch", 512)
    assert ev.band is not None and ev.band.f2 == pytest.approx(1.0)


# ---- refusals --------------------------------------------------------------------------------

REFUSALS = [
    # (params, code, option)
    ({"frobnicate": 1, "zeta": 2}, "unknown_parameter", "frobnicate"),
    ({"time_col": 7}, "column_not_text", "time_col"),
    ({"on_gap": "ignore"}, "unknown_on_gap", "on_gap"),
    ({"estimator": "periodogram"}, "unknown_estimator", "estimator"),
    ({"estimator": "bt"}, "unknown_estimator", "estimator"),  # stored names are canonical
    ({"estimator": None}, "unknown_estimator", "estimator"),
    ({"band": "x"}, "band_malformed", "band"),
    ({"band": [1.0]}, "band_malformed", "band"),
    ({"band": [2.0, 1.0]}, "band_order", "band"),
    ({"band": [1.0, 1.0]}, "band_order", "band"),
    ({"band": [math.nan, 1.0]}, "band_order", "band"),
    ({"band": [-1.0, 1.0]}, "band_order", "band"),
    ({"band": [0.0, math.inf]}, "not_finite", "band"),
    ({"max_lag_s": math.nan}, "not_finite", "max_lag_s"),
    ({"max_lag_s": 10**400}, "not_finite", "max_lag_s"),
    ({"max_lag_s": -5}, "not_positive", "max_lag_s"),
    ({"max_lag_s": 0.0}, "not_positive", "max_lag_s"),
    ({"resolution_hz": -0.1}, "not_positive", "resolution_hz"),
    ({"estimator": "welch", "nperseg": 4}, "not_positive", "nperseg"),
    ({"max_gap_s": 0}, "not_positive", "max_gap_s"),
    ({"max_gap_s": math.inf}, "not_finite", "max_gap_s"),
    ({"max_lag_s": "10"}, "wrong_type", "max_lag_s"),
    ({"max_lag_s": True}, "wrong_type", "max_lag_s"),
    ({"estimator": "welch", "nperseg": 256.5}, "wrong_type", "nperseg"),
    ({"compensate_latency": 1}, "wrong_type", "compensate_latency"),
    ({"detrend": "quadratic"}, "unknown_detrend", "detrend"),
    ({"window": "hann"}, "unknown_window", "window"),
    ({"estimator": "welch", "window": "parzen"}, "unknown_window", "window"),
    ({"estimator": "welch", "max_lag_s": 10.0}, "option_conflict", "max_lag_s"),
    ({"nperseg": 256}, "option_conflict", "nperseg"),
    ({"max_lag_s": 10.0, "resolution_hz": 0.05}, "option_conflict", "max_lag_s"),
    ({"estimator": "welch", "nperseg": 256, "resolution_hz": 0.05}, "option_conflict", "nperseg"),
]


@pytest.mark.parametrize(("params", "code", "option"), REFUSALS)
def test_each_refusal_has_its_code_and_names_its_option(params, code, option):
    with pytest.raises(OptionError) as info:
        AnalysisOptions.from_params(params)
    err = info.value
    assert (err.code, err.option) == (code, option)
    assert str(err) and option.split("_")[0] in str(err)


def test_every_refusal_code_is_exercised():
    codes = {code for _p, code, _o in REFUSALS}
    assert codes == {
        "unknown_parameter",
        "column_not_text",
        "unknown_on_gap",
        "unknown_estimator",
        "band_malformed",
        "band_order",
        "not_finite",
        "not_positive",
        "wrong_type",
        "unknown_detrend",
        "unknown_window",
        "option_conflict",
    }


def test_a_refusal_carries_the_values_its_wording_needs():
    with pytest.raises(OptionError) as info:
        AnalysisOptions.from_params({"zeta": 1, "alpha": 2})
    assert info.value.params["names"] == ["alpha", "zeta"]
    with pytest.raises(OptionError) as info:
        AnalysisOptions.from_params({"estimator": "welch", "max_lag_s": 10.0})
    assert info.value.params == {
        "options": ["max_lag_s", "estimator"],
        "estimator": "welch",
        "applies_to": "blackman-tukey",
    }
    with pytest.raises(OptionError) as info:
        AnalysisOptions.from_params({"band": [2, 1]})
    assert info.value.params == {"value": [2.0, 1.0]}


def test_the_first_refusal_is_the_one_the_web_always_gave_first():
    # the columns before on_gap before the estimator before the band before the numbers
    cases = [
        ({"time_col": 5, "on_gap": "x", "estimator": "y"}, "column_not_text"),
        ({"on_gap": "x", "estimator": "y", "band": [2, 1]}, "unknown_on_gap"),
        ({"estimator": "y", "band": [2, 1]}, "unknown_estimator"),
        ({"band": [2, 1], "max_lag_s": -5}, "band_order"),
        # an infinite band edge used to be found with the record, after the numbers
        ({"band": [0, math.inf], "max_lag_s": -5}, "not_positive"),
    ]
    for params, code in cases:
        with pytest.raises(OptionError) as info:
            AnalysisOptions.from_params(params)
        assert info.value.code == code, params


def test_made_directly_the_options_are_checked_too():
    with pytest.raises(OptionError, match="positive"):
        AnalysisOptions(max_lag_s=-1.0)
    with pytest.raises(OptionError) as info:
        AnalysisOptions(estimator="welch", window="bartlett")
    assert info.value.code == "unknown_window"
    with pytest.raises(ValueError, match="null_keys"):
        AnalysisOptions(max_lag_s=5.0, null_keys=frozenset({"max_lag_s"}))
    assert set(PARAM_KEYS) == set(AnalysisOptions.__dataclass_fields__) - {"null_keys"}


# ---- what needs the record -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "code", "option"),
    [
        ({"max_lag_s": 60.5}, "max_lag_too_long", "max_lag_s"),  # 300 s / 5 = 60 s
        ({"max_lag_s": 1e308}, "not_finite", "max_lag_s"),  # × fs overflows
        ({"band": [0.1, 10.5]}, "band_above_nyquist", "band"),  # fs/2 = 10 Hz
        ({"resolution_hz": 0.001}, "record_too_short", "resolution_hz"),
        ({"estimator": "welch", "nperseg": 3000}, "record_too_short", "nperseg"),
    ],
)
def test_what_the_record_cannot_take_is_check_options(params, code, option):
    opts = AnalysisOptions.from_params(params)  # accepted without the record
    with pytest.raises(OptionError) as info:
        check_options(6000, 20.0, opts)
    assert (info.value.code, info.value.option) == (code, option)


def test_the_longest_lag_the_record_takes_is_accepted():
    check_options(6000, 20.0, AnalysisOptions(max_lag_s=60.0))  # a fifth of 300 s


# ---- the command line ------------------------------------------------------------------------


def _log(tmp_path) -> Path:
    fs = 20.0
    t = np.arange(6000) / fs
    x = 2.0 * np.sin(2 * np.pi * t / 7.3)
    y = x + 0.02 * np.sin(9.0 * t)
    path = tmp_path / "run.csv"
    with path.open("w", encoding="utf-8") as fh:
        fh.write("time_s,reference_deg,device_deg\n")
        for row in zip(t, x, y, strict=True):
            fh.write("{:.4f},{:.6f},{:.6f}\n".format(*row))
    return path


@pytest.mark.parametrize(
    ("flags", "params", "record"),
    [
        (["--max-lag", "-5"], {"max_lag_s": -5.0}, False),
        (["--band", "2", "1"], {"band": [2.0, 1.0]}, False),
        (
            ["--method", "welch", "--max-lag", "10"],
            {"estimator": "welch", "max_lag_s": 10.0},
            False,
        ),
        (["--window", "hann"], {"window": "hann"}, False),
        (["--max-gap", "0"], {"max_gap_s": 0.0}, False),
        (["--max-lag", "60.5"], {"max_lag_s": 60.5}, True),
        (["--band", "0.1", "10.5"], {"band": [0.1, 10.5]}, True),
    ],
)
def test_the_command_line_refuses_as_the_options_do(tmp_path, capsys, flags, params, record):
    with pytest.raises(OptionError) as info:
        opts = AnalysisOptions.from_params(params)
        check_options(6000, 20.0, opts)  # the log below: 300 s at 20 Hz
    assert (info.value.code in {"max_lag_too_long", "band_above_nyquist"}) is record
    code = main(["evaluate", str(_log(tmp_path)), *flags])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err == f"error: {info.value}\n"


def test_the_command_line_evaluates_with_the_options_it_was_given(tmp_path, capsys):
    code = main(
        ["evaluate", str(_log(tmp_path)), "--json", "--method", "welch", "--nperseg", "400"]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    d = json.loads(out)
    assert (d["method"], d["nperseg"], d["window"]) == ("welch", 400, "hann")


def test_the_estimators_are_the_options_estimators():
    assert set(ESTIMATORS) == set(ESTIMATOR_WINDOWS)
