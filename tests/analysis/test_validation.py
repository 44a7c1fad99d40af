"""The validation pack (analysis.validation) and ``python -m analysis validate``.

Truths: the published cases' expected values recomputed here from their own definitions
(exact rational arithmetic on the CSV's decimal strings; the analytic RMS of a lagged sine;
``math.sin`` per sample), and deliberately broken copies of the cases that must fail.
"""

import cmath
import json
import math
import shutil
from fractions import Fraction

import pytest

from analysis.cli import main
from analysis.validation import CASES_DIR, CaseFormatError, load_case, load_cases, run_pack
from analysis.validation.kinds import sines
from analysis.validation.report import tree_sha256


def _copy_case(tmp_path, name, edit=None):
    data = json.loads((CASES_DIR / name).read_text(encoding="utf-8"))
    if edit is not None:
        edit(data)
    folder = tmp_path / "cases"
    folder.mkdir(exist_ok=True)
    (folder / name).write_text(json.dumps(data), encoding="utf-8")
    if (CASES_DIR / "inputs").is_dir() and not (folder / "inputs").exists():
        shutil.copytree(CASES_DIR / "inputs", folder / "inputs")
    return folder


def test_the_published_cases_pass_in_their_quick_form(real_data):
    report = run_pack(quick=True, real_data=real_data)
    failed = [(r.case.id, r.status, r.reason) for r in report.results if r.status != "pass"]
    assert report.status == "pass", failed
    assert {r.case.kind for r in report.results} == {
        "spectral",
        "real_pair",
        "deterministic",
        "budget_monte_carlo",
        "coverage",
    }
    d = report.to_dict()
    assert d["format"] == "dynerr-validation-report/1" and d["variant"] == "quick"
    assert {"analysis", "numpy", "scipy", "python", "analysis_sha256"} <= set(d["software"])
    assert all(c["pass"] for case in d["cases"] for c in case["checks"])


def test_a_case_with_a_wrong_expected_value_fails_and_the_command_exits_1(tmp_path, capsys):
    def wrong(data):
        data["checks"][0]["value"] *= 1.01  # σ 1 % off: far outside rel 1e-9

    folder = _copy_case(tmp_path, "S1-sines-blackman-tukey.json", wrong)
    out = tmp_path / "report.json"
    assert main(["validate", "--cases", str(folder), "--out", str(out)]) == 1
    assert "FAIL" in capsys.readouterr().out
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["status"] == "fail" and d["counts"]["fail"] == 1
    sigma = d["cases"][0]["checks"][0]
    assert sigma["quantity"] == "sigma_deg" and sigma["pass"] is False
    assert sigma["obtained"] == pytest.approx(math.sqrt((0.3**2 + 0.2**2 + 0.05**2) / 2))


def test_absent_real_logs_make_a_skip_and_an_incomplete_report_not_a_pass(tmp_path):
    folder = _copy_case(tmp_path, "R1-nbp1406-gyro-s330.json")
    report = run_pack(folder, real_data=tmp_path / "nowhere")
    (r,) = report.results
    assert r.status == "skip" and "not on this machine" in r.reason
    assert report.status == "incomplete"
    assert main(["validate", "--cases", str(folder), "--real-data", str(tmp_path)]) == 0


def test_an_input_file_whose_hash_differs_is_an_error_that_fails_the_pack(tmp_path):
    folder = _copy_case(tmp_path, "S4-white-noise-csv.json")
    csv = folder / "inputs" / "white-noise-10hz.csv"
    csv.write_text(csv.read_text().replace("0.0,", "0.0,1", 1))
    report = run_pack(folder)
    assert report.results[0].status == "error" and "SHA-256" in report.results[0].reason
    assert report.status == "fail"


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.update(format="other/1"), "'format'"),
        (lambda d: d.pop("truth"), "missing keys"),
        (lambda d: d.update(kind="nope"), "kind 'nope'"),
        (lambda d: d["checks"][0].update(min=0.0), "either 'value' or 'min'/'max'"),
        (lambda d: d["checks"][0].update(rel_tol=-1), "≥ 0"),
        (lambda d: d.update(checks=[]), "non-empty"),
    ],
)
def test_malformed_case_files_are_refused_with_the_file_named(tmp_path, edit, words):
    folder = _copy_case(tmp_path, "S2-sines-welch.json", edit)
    with pytest.raises(CaseFormatError, match=words) as err:
        load_cases(folder)
    assert "S2-sines-welch.json" in str(err.value)


def test_two_cases_with_one_id_are_refused(tmp_path):
    folder = _copy_case(tmp_path, "S2-sines-welch.json")
    shutil.copy(folder / "S2-sines-welch.json", folder / "S2-copy.json")
    with pytest.raises(CaseFormatError, match="also used by"):
        load_cases(folder)


def test_the_sines_generator_is_the_formula_of_the_format():
    # Truth: math.sin per sample, t = k/fs, phase in degrees.
    comps = [(0.3, 0.04, 10.0), (0.05, 1.2, 75.0)]
    got = sines(comps, 10.0, 50)
    for k in (0, 7, 49):
        want = sum(a * math.sin(2 * math.pi * f * k / 10.0 + math.radians(p)) for a, f, p in comps)
        assert got[k] == pytest.approx(want, abs=1e-12)


def test_the_white_noise_case_states_the_record_own_std_and_mean():
    # Truth: exact rational arithmetic on the file's decimal strings.
    case = load_case(CASES_DIR / "S4-white-noise-csv.json")
    rows = (CASES_DIR / case.inputs["signal"]["csv"]).read_text().splitlines()[1:]
    e = [Fraction(r.split(",")[2]) - Fraction(r.split(",")[1]) for r in rows]
    mean = sum(e) / len(e)
    std = math.sqrt(float(sum((v - mean) ** 2 for v in e) / len(e)))
    expected = {c.quantity: c.value for c in case.checks if c.value is not None}
    assert expected["sigma_time_deg"] == pytest.approx(std, rel=1e-12)
    assert expected["mean_deg"] == pytest.approx(float(mean), abs=1e-15)


def test_the_deterministic_case_states_the_analytic_rms_of_a_lagged_sine():
    # Truth: RMS of A·sin(ωt) − g·A·sin(ω(t − τ)) over whole periods = A·|g·e^{−jωτ} − 1|/√2.
    case = load_case(CASES_DIR / "D1-deterministic-table.json")
    g, tau = case.inputs["device"]["gain"], case.inputs["device"]["lag_s"]
    expected = {c.quantity: c.value for c in case.checks}
    for a in case.inputs["amplitudes_deg"]:
        for period in case.inputs["periods_s"]:
            rms = a * abs(g * cmath.exp(-2j * math.pi * tau / period) - 1) / math.sqrt(2)
            assert expected[f"rms_deg[{a},{period}]"] == pytest.approx(rms, rel=1e-12)
            assert expected[f"phase_lag_deg[{a},{period}]"] == pytest.approx(360 * tau / period)


def test_the_source_hash_changes_with_one_byte_of_a_file(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    before = tree_sha256(tmp_path, "*.py")
    (tmp_path / "a.py").write_text("x = 2\n")
    assert tree_sha256(tmp_path, "*.py") != before


def test_every_published_case_names_its_truth_and_provenance():
    for case in load_cases():
        assert len(case.truth) > 40 and len(case.provenance) > 20, case.id
