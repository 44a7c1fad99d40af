"""A bench takes its reference's uncertainty from the standard's valid calibration certificate,
and a run freezes the standards in use on its bench; both are plain calls along the layers
(lab below testing), no hook."""

from __future__ import annotations

import ast
import datetime as dt
from pathlib import Path

import pytest
from django.utils import timezone

import dynerr_web
from dynerr_web.lab.standards.selectors import bench_reference_calibration
from dynerr_web.testing.benchruns.models import RunReference
from tests.web import factories as F

from .test_services import REFERENCE, _cal, _standard

TODAY = timezone.localdate()


def _imports(path: str) -> set[str]:
    """Every module a file imports, inside functions too."""
    out = set()
    for node in ast.walk(ast.parse((Path(dynerr_web.__file__).parent / path).read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_the_label_sheets_take_their_fonts_from_core_not_from_certification():
    imported = _imports("registry/labels.py")
    assert "dynerr_web.core.pdf_fonts" in imported
    assert not {m for m in imported if m.startswith("dynerr_web.certification")}


@pytest.mark.django_db
def test_the_bench_takes_its_reference_uncertainty_from_the_valid_certificate(lead):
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
    ref = bench.reference_data(calibration=bench_reference_calibration(bench, TODAY))
    # Truth: the certificate's U and k, named by the standard and the certificate number.
    assert (ref.ref_uncertainty_deg, ref.ref_k, ref.source) == (0.03, 3.0, f"{standard.code}: C-77")
    ref = bench.reference_data()
    assert (ref.ref_uncertainty_deg, ref.ref_k) == (0.004, 2.0)  # the bench's own fields


@pytest.mark.django_db
def test_a_run_freezes_the_standards_of_its_bench(lead, django_capture_on_commit_callbacks):
    bench = F.make_bench()
    standard = _standard(bench, lead)
    _cal(standard, lead, on=TODAY - dt.timedelta(days=400), due=TODAY - dt.timedelta(days=5))
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(bench=bench))
    assert RunReference.objects.filter(run=run).count() == 1
    run.refresh_from_db()
    assert run.bench_in_calibration is False  # the standard's certificate ran out
    with django_capture_on_commit_callbacks(execute=True):
        other, _ = F.make_run(program=F.make_program(bench=F.make_bench()))
    other.refresh_from_db()
    # A bench without standards: nothing frozen, the bench's own dates decide.
    assert not RunReference.objects.filter(run=other).exists()
    assert other.bench_in_calibration is True
