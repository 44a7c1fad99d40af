"""Architecture issue, item 2: an analysis result's summary is read through one typed, frozen,
schema-versioned ``ResultSummary`` (dynerr_web/testing/benchruns/summary.py) whose ``from_dict`` /
``to_dict`` give every stored summary back exactly, so ``content_sha256`` is unchanged.

The truth is the stored row itself: the summary ``bench_run_analyse`` wrote (read back from
the database) and the ``content_sha256`` recorded with it when the run was analysed."""

from __future__ import annotations

import ast
import copy
import dataclasses
import datetime as dt
import json
from pathlib import Path

import pytest

from dynerr_web.testing.benchruns import summary as rsum
from dynerr_web.testing.benchruns.models import AnalysisResult, Status
from dynerr_web.testing.benchruns.services.analyse import canonical_sha256
from dynerr_web.testing.benchruns.summary import ResultSummary
from dynerr_web.testing.seatrials import services as ref_services
from tests.web import factories as F
from tests.web.certification.factories import make_done_run
from tests.web.testing.seatrials.test_services import GYRO, SEAPATH, _upload

pytestmark = pytest.mark.django_db

ROOT = Path(__file__).resolve().parents[4]

#: Keys a result from before them does not have (removed to make an old-shaped summary).
OLD_MISSING = (
    "dof_sigma",
    "dof_sigma_method",
    "mean_u_deg",
    "mean_dof",
    "mean_ci95_deg",
    "motion_band_source",
    "finding_details",
    "prediction",
    "budget",
    "budget_reason",
    "software",
)

REFERENCE = {  # a bench with reference data: the result carries a GUM budget
    "ref_uncertainty_deg": 0.004,
    "ref_uncertainty_k": 2.0,
    "ref_scale_error": 0.002,
    "timing_uncertainty_s": 0.005,
}


def _analysed(bench, django_capture_on_commit_callbacks) -> AnalysisResult:
    """A run made and analysed through the pipeline (bench_run_create → bench_run_analyse)."""
    program = F.make_program(bench=bench)
    model = F.make_device_model()
    model.resolution_deg = 0.01
    model.save()
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, device=F.make_device(device_model=model))
    run.refresh_from_db()
    assert run.status == Status.DONE, run.error
    return AnalysisResult.objects.get(run=run)  # the JSON as the database gives it back


@pytest.fixture(params=["budget", "no-budget", "band", "compass"])
def result(request, django_capture_on_commit_callbacks) -> AnalysisResult:
    if request.param == "budget":
        return _analysed(F.make_bench(**REFERENCE), django_capture_on_commit_callbacks)
    if request.param == "no-budget":
        return _analysed(F.make_bench(), django_capture_on_commit_callbacks)
    if request.param == "band":
        run = make_done_run(band=(0.05, 0.5))
    else:
        run = make_done_run(kind="compass")
    return AnalysisResult.objects.get(run=run)


def _content_sha256(result: AnalysisResult, summary: dict) -> str:
    """The result's digest as bench_run_analyse computes it, with ``summary`` in its place."""
    return canonical_sha256(
        {
            "analysis_version": result.analysis_version,
            "params": result.params,
            "summary": summary,
            "curves": result.curves,
            "motion_check": result.motion_check,
        }
    )


def test_every_stored_summary_of_a_real_result_round_trips_exactly(result):
    stored = result.summary
    back = ResultSummary.from_dict(stored).to_dict()
    assert back == stored
    # the same JSON text, key order included (the API's ``summary`` field prints it)
    assert json.dumps(back) == json.dumps(stored)
    assert _content_sha256(result, back) == result.content_sha256
    # a new result has every key of schema 1 and nothing else; no schema key is stored
    s = ResultSummary.of(result)
    assert s.absent == frozenset() and s.extra == {}
    assert set(stored) == set(rsum.KEYS) and "schema" not in stored
    assert s.schema_version == rsum.SCHEMA_VERSION == 1


def test_the_typed_attributes_are_the_stored_values(result):
    stored, s = result.summary, ResultSummary.of(result)
    assert s.sigma_deg == stored["sigma_deg"] == result.sigma_deg
    assert s.sigma_ci95_deg == tuple(stored["sigma_ci95_deg"])
    assert s.dof_sigma == stored["dof_sigma"] and s.method == stored["method"]
    assert s.mean_ci95_deg == tuple(stored["mean_ci95_deg"])
    assert s.motion_band_hz == tuple(stored["motion_band_hz"])
    assert s.findings == tuple(stored["findings"])
    assert s.bands is not None and set(s.bands) == set(stored["bands"])
    assert s.budget == rsum.freeze(stored["budget"])
    assert s.budget_reason == stored["budget_reason"]
    assert s.latency == stored["latency"] and s.pair == rsum.freeze(stored["pair"])
    assert s.software == stored["software"]
    # lists are held as tuples (frozen), and the object cannot be changed
    assert isinstance(s.findings, tuple) and isinstance(s.bands["motion"]["ci95_deg"], tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.sigma_deg = 0.0  # type: ignore[misc]
    # to_dict gives new lists and dicts: changing them does not change the summary
    d = s.to_dict()
    d["findings"].append("x")
    d["bands"]["motion"]["sigma_deg"] = -1.0
    assert s.to_dict() == stored


def test_an_old_shaped_summary_reads_its_missing_keys_as_absent_and_writes_them_back_absent(
    result,
):
    old = copy.deepcopy(result.summary)
    for k in OLD_MISSING:
        del old[k]
    s = ResultSummary.from_dict(old)
    assert s.to_dict() == old and json.dumps(s.to_dict()) == json.dumps(old)
    assert s.absent == frozenset(OLD_MISSING)
    assert all(getattr(s, k) is None and not s.stated(k) for k in OLD_MISSING)
    # a setting the summary did not state comes from the result's params
    older = {k: v for k, v in old.items() if k != "resolution_hz"}
    assert ResultSummary.from_dict(older).setting("resolution_hz", {"resolution_hz": 0.5}) == 0.5
    assert ResultSummary.from_dict(old).setting("resolution_hz", {}) == old["resolution_hz"]
    # a stored null is stated (not absent) and written back as null
    nulls = {**old, "band": None}
    assert ResultSummary.from_dict(nulls).stated("band")
    assert ResultSummary.from_dict(nulls).to_dict() == nulls


def test_an_unknown_key_is_kept_and_given_back(result):
    stored = {**copy.deepcopy(result.summary), "legacy_figure": {"values": [1, 2, [3]]}}
    s = ResultSummary.from_dict(stored)
    assert s.extra == {"legacy_figure": {"values": (1, 2, (3,))}}
    assert s.to_dict() == stored and json.dumps(s.to_dict()) == json.dumps(stored)
    assert _content_sha256(result, s.to_dict()) == canonical_sha256(
        {
            "analysis_version": result.analysis_version,
            "params": result.params,
            "summary": stored,
            "curves": result.curves,
            "motion_check": result.motion_check,
        }
    )


def test_the_empty_summary_and_the_builder():
    assert ResultSummary.from_dict({}).to_dict() == {}
    assert ResultSummary.of(None) is None
    with pytest.raises(TypeError, match="not keys of an analysis summary"):
        ResultSummary.build({"sigma_deg": 1.0}, sigma_dgs=1.0)
    with pytest.raises(TypeError):
        ResultSummary.from_dict([])  # type: ignore[arg-type]
    with pytest.raises(KeyError):
        ResultSummary().stated("sigma_dgs")
    # build: the evaluation's keys in their order, latency rewritten in place, added keys after
    built = ResultSummary.build({"n": 3, "latency": None, "notes": []}, pair={}, latency={"a": 1})
    assert list(built.to_dict()) == ["n", "latency", "notes", "pair"]
    assert built.to_dict() == {"n": 3, "latency": {"a": 1}, "notes": [], "pair": {}}


def test_a_sea_trial_summary_round_trips_too(real_data, django_capture_on_commit_callbacks):
    # SeaTrialReference.summary: the same shape (the evaluation, its pair, the software)
    with django_capture_on_commit_callbacks(execute=True):
        trial = ref_services.sea_trial_create(
            name="NBP1406 gyro vs Seapath",
            device_model=F.make_device_model(kind="gyrocompass", name="Gyro G1"),
            vessel="RVIB N.B. Palmer",
            axis="yaw",
            reference_instrument="Kongsberg Seapath 330",
            trial_date=dt.date(2014, 8, 1),
            reference_log=_upload(real_data, SEAPATH),
            device_log=_upload(real_data, GYRO),
            user=F.make_user(),
        )
    trial.refresh_from_db()
    assert trial.status == Status.DONE, trial.error
    stored = trial.summary
    s = ResultSummary.of(trial)
    assert s.to_dict() == stored and json.dumps(s.to_dict()) == json.dumps(stored)
    assert s.absent == frozenset(rsum.KEYS) - set(stored)
    assert s.budget is None and not s.stated("budget")


# ---- the rule: no summary["…"] read outside benchruns/summary.py ---------------------------

#: The one module that reads a summary by key.
ALLOWED = {"dynerr_web/testing/benchruns/summary.py"}
#: ``RawFile.summary`` (dynerr_web/rawfiles) is another JSON, the reader's summary of a stored
#: log; its one entry read by key is the parse cache's ``"parsed"`` (rawfiles/parsecache.py,
#: rawfiles/services.py). That key name is excluded; every other key is an analysis summary's.
OTHER_SUMMARY_KEYS = {"parsed"}


def _summaryish(node: ast.AST, tainted: set[str]) -> bool:
    """``summary``, ``x.summary``, ``x.summary or {}``, or a name bound to one of them."""
    if isinstance(node, ast.Name):
        return node.id == "summary" or node.id in tainted
    if isinstance(node, ast.Attribute):
        return node.attr == "summary"
    if isinstance(node, ast.BoolOp):
        return any(_summaryish(v, tainted) for v in node.values)
    return False


def _tainted(tree: ast.AST) -> set[str]:
    """Names assigned from a ``.summary`` (``s = result.summary or {}``)."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            pairs = [(target, node.value)]
            if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                pairs = list(zip(target.elts, node.value.elts, strict=False))
            for t, v in pairs:
                if (
                    isinstance(t, ast.Name)
                    and _summaryish(v, set())
                    and not isinstance(v, ast.Name)
                ):
                    names.add(t.id)
    return names


def _key(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def keyed_reads(source: str) -> list[tuple[int, str]]:
    """(line, key) of every ``summary["key"]`` / ``summary.get("key")`` in ``source``."""
    tree = ast.parse(source)
    tainted = _tainted(tree)
    out = []
    for node in ast.walk(tree):
        key = None
        if isinstance(node, ast.Subscript) and _summaryish(node.value, tainted):
            key = _key(node.slice)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("get", "pop", "setdefault")
            and _summaryish(node.func.value, tainted)
            and node.args
        ):
            key = _key(node.args[0])
        if key is not None and key not in OTHER_SUMMARY_KEYS:
            out.append((node.lineno, key))
    return out


def test_the_rule_finds_every_shape_of_a_keyed_read():
    code = """
summary = result.summary or {}
a = summary["pair"]
b = (result.summary or {}).get("band")
c = obj.summary.get("bands", {})
s = result.summary or {}
d = s.get("dof_sigma")
e, params = result.summary or {}, result.params or {}
f = e.get("resolution_hz")
summary["software"] = {}
g = raw.summary.get("parsed")
h = summary.bands
"""
    assert sorted(k for _, k in keyed_reads(code)) == sorted(
        ["pair", "band", "bands", "dof_sigma", "resolution_hz", "software"]
    )


def test_no_module_but_summary_py_reads_a_summary_by_string_key():
    bad = []
    for path in sorted((ROOT / "dynerr_web").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel in ALLOWED or "/migrations/" in rel:
            continue
        bad += [f"{rel}:{line}: summary[{key!r}]" for line, key in keyed_reads(path.read_text())]
    assert bad == []
