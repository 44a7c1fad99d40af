"""API serializers of sea-state profiles and bench programs."""

from __future__ import annotations

from rest_framework import serializers

from analysis.program import MOTION_ABORT_DB, MOTION_ALARM_DB
from dynerr_web.core.filters import (
    ListFilter,
    bool_filter,
    choice_filter,
    id_filter,
    text_filter,
)
from dynerr_web.lab.benches.models import Axis

from .models import BenchProgram, SeaStateProfile
from .services import ON_EXCEED

__all__ = [
    "ProfileCreateInput",
    "ProfileDetailSerializer",
    "ProfileListFilter",
    "ProfileSerializer",
    "ProfileVersionInput",
    "ProgramDetailSerializer",
    "ProgramInput",
    "ProgramListFilter",
    "ProgramSerializer",
]

_PROFILE_FIELDS = [
    "id",
    "family",
    "version",
    "name",
    "axis",
    "vessel",
    "displacement_t",
    "source",
    "band_lo_hz",
    "band_hi_hz",
    "sigma_deg",
    "peak_hz",
    "supersedes",
    "created_at",
]


class ProfileSerializer(serializers.ModelSerializer):
    class Meta:
        model = SeaStateProfile
        fields = _PROFILE_FIELDS


class ProfileDetailSerializer(serializers.ModelSerializer):
    """With the spectrum: ``f`` (Hz), ``G`` (deg²/Hz), ``band``, and for a record the raw curve
    in ``meta``."""

    class Meta:
        model = SeaStateProfile
        fields = [*_PROFILE_FIELDS, "params", "spectrum"]


class ProfileCreateInput(serializers.Serializer):
    """One of three sources: ``parametric`` (a wave spectrum through a 1-DOF hull response),
    ``table`` (``f``/``G`` arrays or a two-column CSV ``table_file``), ``sea_trial`` (a record
    file ``record_file`` holding the angle, or an analysed ``sea_trial``)."""

    # a field named like Field.source: the metaclass moves it into _declared_fields, which
    # the stubs do not model (a Serializer is a Field)
    source = serializers.ChoiceField(choices=SeaStateProfile.Source.choices)  # type: ignore[assignment]
    name = serializers.CharField(max_length=160)
    family = serializers.SlugField(max_length=80)
    axis = serializers.ChoiceField(choices=Axis.choices)
    vessel = serializers.CharField(max_length=160, required=False, allow_blank=True, default="")
    displacement_t = serializers.FloatField(required=False, allow_null=True, default=None)
    band_lo_hz = serializers.FloatField(required=False, allow_null=True, default=None)
    band_hi_hz = serializers.FloatField(required=False, allow_null=True, default=None)
    # parametric
    model = serializers.ChoiceField(choices=["jonswap", "pm"], required=False)
    hs_m = serializers.FloatField(required=False, help_text="significant wave height, m")
    tp_s = serializers.FloatField(required=False, help_text="peak period, s")
    gamma = serializers.FloatField(required=False, default=3.3)
    roll_period_s = serializers.FloatField(required=False, help_text="natural period, s")
    damping = serializers.FloatField(required=False, help_text="damping ratio ζ")
    slope_coefficient = serializers.FloatField(required=False, default=1.0)
    # table
    f = serializers.ListField(
        child=serializers.FloatField(), required=False, help_text="frequencies, Hz"
    )
    G = serializers.ListField(
        child=serializers.FloatField(), required=False, help_text="one-sided PSD, deg²/Hz"
    )
    table_file = serializers.FileField(required=False)
    # sea trial
    record_file = serializers.FileField(required=False)
    sea_trial = serializers.IntegerField(required=False)

    def validate(self, data):
        src = data["source"]
        need = {"parametric": ("model", "hs_m", "tp_s", "roll_period_s", "damping")}.get(src, ())
        missing = [k for k in need if data.get(k) is None]
        if missing:
            raise serializers.ValidationError(
                {k: ["Required for a parametric profile."] for k in missing}, code="required"
            )
        if src == "table" and not (data.get("table_file") or (data.get("f") and data.get("G"))):
            raise serializers.ValidationError(
                {"table_file": ["Give table_file, or f and G."]}, code="table_or_arrays_required"
            )
        if src == "sea_trial" and not (data.get("record_file") or data.get("sea_trial")):
            raise serializers.ValidationError(
                {"record_file": ["Give record_file or sea_trial."]}, code="record_or_trial_required"
            )
        lo, hi = data.get("band_lo_hz"), data.get("band_hi_hz")
        if (lo is None) != (hi is None):
            raise serializers.ValidationError(
                {"band_hi_hz": ["Give both band edges or none."]}, code="band_incomplete"
            )
        return data


class ProfileVersionInput(serializers.Serializer):
    name = serializers.CharField(max_length=160, required=False)
    vessel = serializers.CharField(max_length=160, required=False, allow_blank=True)
    displacement_t = serializers.FloatField(required=False, allow_null=True)
    band_lo_hz = serializers.FloatField(required=False)
    band_hi_hz = serializers.FloatField(required=False)
    hs_m = serializers.FloatField(required=False)
    tp_s = serializers.FloatField(required=False)
    gamma = serializers.FloatField(required=False)
    roll_period_s = serializers.FloatField(required=False)
    damping = serializers.FloatField(required=False)
    slope_coefficient = serializers.FloatField(required=False)
    model = serializers.ChoiceField(choices=["jonswap", "pm"], required=False)

    def validate(self, data):
        lo, hi = data.pop("band_lo_hz", None), data.pop("band_hi_hz", None)
        if (lo is None) != (hi is None):
            raise serializers.ValidationError(
                {"band_hi_hz": ["Give both band edges or none."]}, code="band_incomplete"
            )
        if lo is not None:
            data["band"] = (lo, hi)
        if not data:
            raise serializers.ValidationError(
                {"non_field_errors": ["Nothing to change."]}, code="nothing_to_change"
            )
        return data


_PROGRAM_FIELDS = [
    "id",
    "code",
    "profile",
    "bench",
    "seed",
    "duration_s",
    "n_components",
    "scale",
    "alarm_db",
    "abort_db",
    "sigma_deg",
    "notes",
    "created_at",
]


class ProgramSerializer(serializers.ModelSerializer):
    bench_code = serializers.CharField(source="bench.code", read_only=True)
    profile_name = serializers.CharField(source="profile.__str__", read_only=True)

    class Meta:
        model = BenchProgram
        fields = [*_PROGRAM_FIELDS, "bench_code", "profile_name"]


class ProgramDetailSerializer(ProgramSerializer):
    """With the components (``f_hz``, ``amplitude_deg``, ``phase_rad``, ``df_hz``) and limits."""

    class Meta(ProgramSerializer.Meta):
        fields = [*ProgramSerializer.Meta.fields, "limits", "program"]


class ProgramInput(serializers.Serializer):
    profile = serializers.PrimaryKeyRelatedField(queryset=SeaStateProfile.objects.all())
    bench = serializers.CharField(help_text="bench code or id")
    seed = serializers.IntegerField(min_value=0)
    duration_s = serializers.FloatField(default=900.0, min_value=1.0)
    n_components = serializers.IntegerField(
        required=False, allow_null=True, default=None, min_value=1
    )
    on_exceed = serializers.ChoiceField(choices=ON_EXCEED, default="error")
    alarm_db = serializers.FloatField(default=MOTION_ALARM_DB)
    abort_db = serializers.FloatField(default=MOTION_ABORT_DB)
    code = serializers.SlugField(max_length=80, required=False, allow_null=True, default=None)
    notes = serializers.CharField(required=False, allow_blank=True, default="")


class ProfileListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/profiles/``."""

    axis = choice_filter(Axis, "motion axis")
    # a field named like Field.source (see ProfileCreateInput)
    source = choice_filter(SeaStateProfile.Source, "where the spectrum comes from")  # type: ignore[assignment]
    family = serializers.SlugField(required=False, max_length=80, help_text="profile family")
    q = text_filter("name or vessel contains")
    latest = bool_filter("only the newest version of each family")


class ProgramListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/programs/``."""

    profile = id_filter("sea-state profile")
    bench = id_filter("bench")
    axis = choice_filter(Axis, "motion axis")
