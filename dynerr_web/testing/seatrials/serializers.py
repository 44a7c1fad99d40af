"""API serializers of sea-trial references."""

from __future__ import annotations

from rest_framework import serializers

from analysis.estimators import DEFAULT_ESTIMATOR, ESTIMATORS
from dynerr_web.core.api import OptionalBooleanField
from dynerr_web.core.filters import (
    ListFilter,
    choice_filter,
    id_filter,
    text_filter,
)
from dynerr_web.lab.benches.models import Axis
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.benchruns.serializers import RawFileLinkSerializer

from .models import SeaTrialReference

__all__ = ["DeriveProfileInput", "SeaTrialCreateInput", "SeaTrialListFilter", "SeaTrialSerializer"]


class SeaTrialFileSerializer(RawFileLinkSerializer):
    """A sea trial's file as the trial names it (download ``?trial=<id>``)."""

    owner_param = "trial"
    owner_attr = "trial_id"


class SeaTrialSerializer(serializers.ModelSerializer):
    device_model_name = serializers.CharField(source="device_model.__str__", read_only=True)
    device_serial = serializers.CharField(
        source="device.serial", read_only=True, default=None, allow_null=True
    )
    raw_files = SeaTrialFileSerializer(source="file_links", many=True, read_only=True)

    class Meta:
        model = SeaTrialReference
        fields = [
            "id",
            "name",
            "device",
            "device_serial",
            "device_model",
            "device_model_name",
            "vessel",
            "displacement_t",
            "axis",
            "heading",
            "reference_instrument",
            "trial_date",
            "profile",
            "derived_profile",
            "status",
            "error",
            "attempts",
            "started_at",
            "finished_at",
            "analysis_version",
            "sigma_deg",
            "mean_deg",
            "summary",
            "params",
            "raw_files",
            "created_at",
        ]


# A sea trial's upload; its analysis options (estimator, compensate_latency) are checked by the
# service (analysis.options.AnalysisOptions). No docstring: it would be the schema's description.
class SeaTrialCreateInput(serializers.Serializer):
    name = serializers.CharField(max_length=160)
    device_model = serializers.CharField(help_text="model id or name")
    device = serializers.CharField(required=False, allow_blank=True, help_text="serial number")
    vessel = serializers.CharField(max_length=160)
    displacement_t = serializers.FloatField(required=False, allow_null=True, default=None)
    axis = serializers.ChoiceField(choices=Axis.choices)
    reference_instrument = serializers.CharField(max_length=200)
    trial_date = serializers.DateField()
    reference_log = serializers.FileField(help_text="reference instrument log, NMEA or CSV")
    device_log = serializers.FileField(help_text="device log on its own clock, NMEA or CSV")
    heading = OptionalBooleanField()
    profile = serializers.IntegerField(required=False, allow_null=True, default=None)
    estimator = serializers.ChoiceField(choices=ESTIMATORS, default=DEFAULT_ESTIMATOR)
    compensate_latency = OptionalBooleanField()


class DeriveProfileInput(serializers.Serializer):
    name = serializers.CharField(max_length=160)
    family = serializers.SlugField(max_length=80)
    band_lo_hz = serializers.FloatField(required=False, allow_null=True, default=None)
    band_hi_hz = serializers.FloatField(required=False, allow_null=True, default=None)


class SeaTrialListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/sea-trials/``."""

    device_model = id_filter("device model")
    device = id_filter("device")
    profile = id_filter("sea-state profile")
    axis = choice_filter(Axis, "motion axis")
    status = choice_filter(Status, "analysis status")
    q = text_filter("name or vessel contains")
