"""standards plugs into the apps below it (benches, benchruns, certificates) through the hooks
and the registry they declare, connected in ``StandardsConfig.ready``; none of them imports
standards."""

from __future__ import annotations

import ast
import datetime as dt
from pathlib import Path

import pytest
from django.utils import timezone

import dynerr_web
from dynerr_web.benches.hooks import reference_calibration_hook
from dynerr_web.benchruns.hooks import bench_in_calibration_hook, run_created_hook
from dynerr_web.standards import selectors, services
from dynerr_web.standards.models import RunReference
from tests.web import factories as F

from .test_services import REFERENCE, _cal, _standard

TODAY = timezone.localdate()


def _imports(package: str) -> set[str]:
    """Every module a package's (or a module's) files import, inside functions too."""
    out = set()
    root = Path(dynerr_web.__file__).parent / package
    for path in [root] if root.suffix == ".py" else root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                out.add(node.module)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
    return out


@pytest.mark.parametrize("package", ["benches", "benchruns", "certificates", "devices"])
def test_the_apps_below_standards_do_not_import_it(package):
    assert not {m for m in _imports(package) if m.startswith("dynerr_web.standards")}


def test_the_label_sheets_take_their_fonts_from_core_not_from_certificates():
    imported = _imports("devices/labels.py")
    assert "dynerr_web.core.pdf_fonts" in imported
    assert not {m for m in imported if m.startswith("dynerr_web.certificates")}


def test_the_standards_app_connects_its_answers():
    assert selectors.bench_reference_calibration in list(reference_calibration_hook)
    assert services.references_in_calibration in list(bench_in_calibration_hook)
    assert services.run_references_freeze in list(run_created_hook)


@pytest.mark.django_db
def test_the_bench_asks_the_hook_for_its_reference_uncertainty(lead):
    bench = F.make_bench(**REFERENCE)
    standard = _standard(bench, lead)
    _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=30),
        due=TODAY + dt.timedelta(days=335),
        u=0.03,
        k=3.0,
        number="C-77",
    )
    ref = bench.reference_data(on=TODAY)
    # Truth: the certificate's U and k, named by the standard and the certificate number.
    assert (ref.ref_uncertainty_deg, ref.ref_k, ref.source) == (0.03, 3.0, f"{standard.code}: C-77")
    reference_calibration_hook.disconnect(selectors.bench_reference_calibration)
    try:
        ref = bench.reference_data(on=TODAY)
    finally:
        reference_calibration_hook.connect(selectors.bench_reference_calibration)
    assert (ref.ref_uncertainty_deg, ref.ref_k) == (0.004, 2.0)  # the bench's own fields


@pytest.mark.django_db
def test_a_run_freezes_its_standards_through_the_run_created_hook(
    lead, django_capture_on_commit_callbacks
):
    bench = F.make_bench()
    standard = _standard(bench, lead)
    _cal(standard, lead, on=TODAY - dt.timedelta(days=400), due=TODAY - dt.timedelta(days=5))
    program = F.make_program(bench=bench)
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program)
    assert RunReference.objects.filter(run=run).count() == 1
    run.refresh_from_db()
    assert run.bench_in_calibration is False  # the standard's certificate ran out
    run_created_hook.disconnect(services.run_references_freeze)
    bench_in_calibration_hook.disconnect(services.references_in_calibration)
    try:
        with django_capture_on_commit_callbacks(execute=True):
            other, _ = F.make_run(program=program)
    finally:
        run_created_hook.connect(services.run_references_freeze)
        bench_in_calibration_hook.connect(services.references_in_calibration)
    other.refresh_from_db()
    # Without standards connected: nothing frozen, the bench's own dates decide.
    assert not RunReference.objects.filter(run=other).exists()
    assert other.bench_in_calibration is True
