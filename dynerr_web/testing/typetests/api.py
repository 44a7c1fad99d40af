"""API of type tests (read-only): a device's record with every planned test's status and
latest result, and a result with its checks, parts and raw files' SHA-256. Every role reads,
as the pages."""

from __future__ import annotations

from rest_framework import mixins, viewsets

from dynerr_web.core.roles import EVERYONE

from . import selectors
from .models import TypeTestRecord, TypeTestResult
from .serializers import TypeTestRecordSerializer, TypeTestResultSerializer

__all__ = ["TypeTestRecordViewSet", "TypeTestResultViewSet"]


class TypeTestRecordViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Type-test records, one per device: the plan's tests in order with their clause(s),
    status (missing / passed / failed) and latest result's checks, and the record's verdict."""

    read_roles = EVERYONE
    serializer_class = TypeTestRecordSerializer
    queryset = TypeTestRecord.objects.select_related("device", "plan").order_by("pk")

    def get_object(self):
        return self._with_rows(super().get_object())

    def paginate_queryset(self, queryset):
        page = super().paginate_queryset(queryset)
        return [self._with_rows(r) for r in page] if page is not None else None

    @staticmethod
    def _with_rows(record: TypeTestRecord) -> TypeTestRecord:
        rows = selectors.record_rows(record)
        record.rows = rows  # type: ignore[attr-defined]
        record.verdict = selectors.record_verdict(rows)  # type: ignore[attr-defined]
        return record


class TypeTestResultViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Type-test results: the checks (rate band, value, U, limit, verdict, clause), the
    analysis parts and the raw files with their SHA-256."""

    read_roles = EVERYONE
    serializer_class = TypeTestResultSerializer
    queryset = (
        TypeTestResult.objects.select_related("record", "item")
        .prefetch_related("file_links__raw_file")
        .order_by("pk")
    )
