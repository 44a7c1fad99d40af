"""API serializers of type-test records and results (read-only)."""

from __future__ import annotations

from rest_framework import serializers

from .models import TypeTestRecord, TypeTestResult
from .selectors import RECORD_VERDICTS, STATUSES

__all__ = [
    "TypeTestCheckSerializer",
    "TypeTestRecordSerializer",
    "TypeTestResultSerializer",
    "TypeTestRowSerializer",
]


class TypeTestCheckSerializer(serializers.Serializer):
    """One check of a result: the quantity in its rate band, value, U (k = 2), limit, rule,
    verdict and the clause it was judged by."""

    name = serializers.CharField()
    band = serializers.CharField(help_text="the rate band it was judged in, '' for none")
    value = serializers.FloatField(allow_null=True)
    unit = serializers.CharField()
    U = serializers.FloatField(allow_null=True)
    limit = serializers.FloatField(allow_null=True)
    sense = serializers.CharField()
    rule = serializers.CharField()
    verdict = serializers.CharField()
    clause = serializers.CharField(source="source", help_text="the clause it was judged by")


class TypeTestFileSerializer(serializers.Serializer):
    """A result's raw file as the result names it, with its SHA-256."""

    id = serializers.IntegerField(source="raw_file_id")
    name = serializers.CharField()
    role = serializers.CharField(source="file_role")
    size = serializers.IntegerField()
    sha256 = serializers.CharField()


class TypeTestResultSerializer(serializers.ModelSerializer):
    device = serializers.IntegerField(source="record.device_id", read_only=True)
    test = serializers.CharField(source="item.test", read_only=True)
    preset = serializers.CharField(source="item.preset", read_only=True)
    position = serializers.IntegerField(source="item.position", read_only=True)
    checks = TypeTestCheckSerializer(many=True, read_only=True)
    parts = serializers.ListField(child=serializers.JSONField(), read_only=True)
    raw_files = TypeTestFileSerializer(source="file_links", many=True, read_only=True)

    class Meta:
        model = TypeTestResult
        fields = [
            "id",
            "record",
            "device",
            "item",
            "position",
            "test",
            "preset",
            "verdict",
            "schema",
            "analysis_version",
            "checks",
            "parts",
            "raw_files",
            "created_at",
        ]
        read_only_fields = fields


class TypeTestRowSerializer(serializers.Serializer):
    """One planned test of a record: its clause(s), status and latest result."""

    item = serializers.IntegerField(source="item.pk")
    position = serializers.IntegerField(source="item.position")
    test = serializers.CharField(source="item.test")
    preset = serializers.CharField(source="item.preset")
    rule = serializers.CharField(source="item.rule")
    sources = serializers.ListField(child=serializers.CharField())
    # not "status": the name would collide with the run's status enum in the schema
    item_status = serializers.ChoiceField(source="status", choices=STATUSES)
    result = serializers.IntegerField(source="result.pk", allow_null=True, default=None)
    checks = TypeTestCheckSerializer(many=True)
    n_results = serializers.IntegerField()


class TypeTestRecordSerializer(serializers.ModelSerializer):
    device_serial = serializers.CharField(source="device.serial", read_only=True)
    plan_name = serializers.CharField(source="plan.name", read_only=True)
    record_verdict = serializers.ChoiceField(
        source="verdict", choices=RECORD_VERDICTS, read_only=True
    )
    rows = TypeTestRowSerializer(many=True, read_only=True)

    class Meta:
        model = TypeTestRecord
        fields = [
            "id",
            "device",
            "device_serial",
            "plan",
            "plan_name",
            "record_verdict",
            "rows",
            "created_at",
        ]
        read_only_fields = fields
