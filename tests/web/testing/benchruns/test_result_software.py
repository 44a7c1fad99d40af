"""Every result records the numerics that computed it: analysis, numpy, scipy, Python."""

from __future__ import annotations

import platform

import numpy
import pytest
import scipy

import analysis
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_a_result_records_the_numpy_and_scipy_it_ran_on(django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(duration_s=300))
    result = AnalysisResult.objects.get(run=run)
    # Truth: the versions of the modules this very process imported.
    assert result.summary["software"] == {
        "analysis": analysis.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }
    assert result.analysis_version == analysis.__version__
