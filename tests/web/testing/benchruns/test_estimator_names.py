"""The web side offers exactly the analysis's estimators, each with a translated label.

Truth: ``analysis.estimators.ESTIMATORS`` (the one definition of the names).
"""

from __future__ import annotations

from django.utils import translation

from analysis.estimators import ESTIMATORS
from dynerr_web.testing.benchruns import forms, serializers, services, views
from dynerr_web.testing.seatrials import forms as reference_forms
from dynerr_web.testing.seatrials import serializers as reference_serializers


def test_forms_and_api_offer_the_analysis_estimators_in_its_order():
    assert services.ESTIMATORS is ESTIMATORS
    assert [name for name, _ in forms.ESTIMATOR_CHOICES] == list(ESTIMATORS)
    run_field = serializers.BenchRunCreateInput().fields["estimator"]
    assert list(run_field.choices) == list(ESTIMATORS)
    trial = reference_serializers.SeaTrialCreateInput().fields["estimator"]
    assert list(trial.choices) == list(ESTIMATORS)
    assert [n for n, _ in reference_forms.SeaTrialForm().fields["estimator"].choices] == (
        list(ESTIMATORS)
    )


def test_every_estimator_has_a_proper_name_and_a_russian_label():
    assert set(views.ESTIMATOR_NAMES) == set(ESTIMATORS)
    with translation.override("ru"):
        labels = [str(label) for _, label in forms.ESTIMATOR_CHOICES]
    english = [str(label) for _, label in forms.ESTIMATOR_CHOICES]
    assert all(labels) and labels != english
