"""Shared pieces of the REST API (``/api/v1/``) and the core endpoints: who am I, the audit trail.

Every view declares ``read_roles`` / ``write_roles`` (and ``action_roles`` where an action
differs); :class:`~dynerr_web.core.permissions.RolePermission` denies anything undeclared.
Views validate with an input serializer, call a service, and render with an output serializer;
a service's Django ``ValidationError`` becomes a 400 with the same messages.

Every error body also names the stable code of each message (:func:`exception_handler`):
``{"detail": text, "code": code}``, and a 400 adds ``"errors": {field: [{"message": text,
"code": code}]}`` beside the ``{field: [text]}`` it always had.
"""

from __future__ import annotations

from typing import Any, cast

from django.core.exceptions import ObjectDoesNotExist
from django.core.exceptions import PermissionDenied as DjangoPermissionDenied
from django.core.exceptions import ValidationError as DjangoValidationError
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, extend_schema, extend_schema_view
from rest_framework import mixins, serializers, viewsets
from rest_framework.exceptions import APIException, ErrorDetail, PermissionDenied, ValidationError
from rest_framework.response import Response
from rest_framework.views import APIView
from rest_framework.views import exception_handler as drf_exception_handler

from .filters import ListFilter, list_filters, text_filter
from .models import AuditEntry
from .roles import AUDIT_READERS, EVERYONE, LABELS, user_roles
from .unavailable import RETRY_AFTER_S, unavailable

__all__ = [
    "AUDIT_READERS",
    "IDEMPOTENCY_KEY_PARAMETER",
    "AuditEntryViewSet",
    "MeView",
    "OptionalBooleanField",
    "created_response",
    "drf_error",
    "exception_handler",
    "idempotency_key",
    "lookup",
]

#: The ``Idempotency-Key`` header of the upload POSTs, as the OpenAPI schema documents it.
IDEMPOTENCY_KEY_PARAMETER = OpenApiParameter(
    "Idempotency-Key",
    OpenApiTypes.STR,
    location=OpenApiParameter.HEADER,
    required=False,
    description="A key of your own for this upload (1–200 printable ASCII characters, e.g. a "
    "UUID). Send the same key when you retry a POST whose answer you did not get: "
    "the retry answers 200 with the object the first request made (header "
    "`Idempotent-Replayed: true`) instead of making a second one. The same key "
    "with other files or choices is refused with 400. Keys are per user.",
)


def _refusal_codes(exc: DjangoValidationError) -> dict[str, list[str]]:
    """``{field: [code]}`` of the reader refusals inside `exc` (see core/refusals.py)."""
    from .refusals import REFUSAL_CODES  # words with gettext: imported when needed

    known = REFUSAL_CODES | {"log_refused"}
    items = exc.error_dict.items() if hasattr(exc, "error_dict") else [("__all__", exc.error_list)]
    out = {}
    for field, errors in items:
        codes = [cast(str, e.code) for e in errors if getattr(e, "code", None) in known]
        if codes:
            out["non_field_errors" if field == "__all__" else field] = codes
    return out


def drf_error(exc: DjangoValidationError) -> ValidationError:
    """The DRF 400 carrying a Django ``ValidationError``'s messages (per field when it has them).

    A refused log adds ``"codes": {field: [code]}``: the reader's stable refusal code (e.g.
    ``"not_a_number"``) beside its message, for a client that words it itself.
    """
    body: dict[str, Any]
    if hasattr(exc, "error_dict"):
        body = {
            ("non_field_errors" if k == "__all__" else k): _details(v)
            for k, v in exc.error_dict.items()
        }
    else:
        body = {"non_field_errors": _details(exc.error_list)}
    codes = _refusal_codes(exc)
    if codes:
        body["codes"] = codes
    return ValidationError(body, code="invalid")


def _details(errors: list[DjangoValidationError]) -> list[ErrorDetail]:
    """Each error's message (its params applied) as DRF's ``ErrorDetail`` keeping its code."""
    # a ValidationError without an error_dict iterates over its messages (str)
    return [
        ErrorDetail(cast(str, message), code=error.code or "invalid")
        for error in errors
        for message in error
    ]


def _coded(detail):
    """DRF's error detail with each text as ``{"message": text, "code": code}``."""
    if isinstance(detail, dict):
        return {k: _coded(v) for k, v in detail.items()}
    if isinstance(detail, list):
        return [_coded(v) for v in detail]
    return {"message": str(detail), "code": getattr(detail, "code", None) or "invalid"}


#: Keys of a 400 body that are not a field's messages.
_NOT_FIELDS = frozenset({"codes", "errors"})


def exception_handler(exc, context):
    """DRF's error response plus the stable code of each message (settings' EXCEPTION_HANDLER).

    ``{"detail": text}`` gains ``"code"`` (e.g. ``"not_found"``, ``"permission_denied"``);
    a database or storage outage (``core.unavailable``) is a 503 ``{"detail", "code":
    "database_unavailable" | "storage_unavailable"}`` with ``Retry-After``;
    a service's Django ``ValidationError`` is the 400 :func:`drf_error` makes of it (the one
    handler of service errors: views call services directly); a 400
    ``{field: [text, ...]}`` keeps its keys and gains ``"errors": {field: [{"message":
    text, "code": code}, ...]}`` (e.g. ``"required"``, ``"band_order"``).
    """
    if isinstance(exc, DjangoValidationError):  # a service's refusal: a 400 with its messages
        exc = drf_error(exc)
    elif isinstance(exc, DjangoPermissionDenied) and str(exc):  # the service's own words
        exc = PermissionDenied(str(exc))
    outage = unavailable(exc)
    if outage is not None:  # a lost database or a full/read-only storage: 503, not 500
        code, message = outage
        return Response(
            {"detail": message, "code": code},
            status=503,
            headers={"Retry-After": str(RETRY_AFTER_S)},
        )
    response = drf_exception_handler(exc, context)  # Http404 → NotFound, PermissionDenied…
    data = getattr(response, "data", None)
    if not isinstance(data, dict):
        return response  # no response, or a bare list of messages
    if isinstance(exc, ValidationError):
        data["errors"] = {k: _coded(v) for k, v in data.items() if k not in _NOT_FIELDS}
    elif "detail" in data and "code" not in data:
        data["code"] = getattr(data["detail"], "code", None) or APIException.default_code
    return response


def idempotency_key(request) -> str | None:
    """The request's ``Idempotency-Key`` header, or None."""
    return request.headers.get("Idempotency-Key") or None


def created_response(obj, data) -> Response:
    """201 for a new object; 200 with ``Idempotent-Replayed: true`` for the object an earlier
    request with the same idempotency key made."""
    if getattr(obj, "replayed", False):
        return Response(data, status=200, headers={"Idempotent-Replayed": "true"})
    return Response(data, status=201)


def lookup(queryset, field: str, value, *attrs: str):
    """The single object of `queryset` whose `attrs` (tried in order) equal `value`.

    Numbers are tried as primary keys first. Raises a 400 naming `field` when nothing matches.
    """
    text = str(value).strip()
    tries = (["pk"] if text.isdigit() else []) + list(attrs)
    for attr in tries:
        try:
            return queryset.get(**{attr: text})
        except (ObjectDoesNotExist, ValueError):
            continue
        except queryset.model.MultipleObjectsReturned:
            raise ValidationError({field: [f"{text!r} is ambiguous."]}, code="ambiguous") from None
    raise ValidationError(
        {field: [f"No {queryset.model._meta.verbose_name} {text!r}."]}, code="does_not_exist"
    )


class OptionalBooleanField(serializers.BooleanField):
    """A boolean that stays None when a multipart form leaves it out (DRF would say False)."""

    default_empty_html = serializers.empty

    def __init__(self, **kwargs):
        kwargs.setdefault("required", False)
        kwargs.setdefault("allow_null", True)
        kwargs.setdefault("default", None)
        super().__init__(**kwargs)


class MeSerializer(serializers.Serializer):
    id = serializers.IntegerField()
    username = serializers.CharField()
    full_name = serializers.CharField()
    roles = serializers.ListField(child=serializers.CharField())
    role_labels = serializers.ListField(child=serializers.CharField())


class MeView(APIView):
    """The signed-in user and the roles they hold."""

    read_roles = EVERYONE

    @extend_schema(responses=MeSerializer, summary="The current user and roles")
    def get(self, request):
        roles = sorted(user_roles(request.user))
        data = {
            "id": request.user.pk,
            "username": request.user.get_username(),
            "full_name": request.user.get_full_name(),
            "roles": roles,
            "role_labels": [str(LABELS[r]) for r in roles],
        }
        return Response(MeSerializer(data).data)


class AuditEntrySerializer(serializers.ModelSerializer):
    class Meta:
        model = AuditEntry
        fields = [
            "seq",
            "at",
            "actor_username",
            "action",
            "model",
            "object_pk",
            "object_repr",
            "changes",
            "reason",
            "prev_hash",
            "hash",
        ]


class AuditEntryListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/audit-entries/``."""

    model = text_filter("model label, e.g. certificates.certificate", max_length=100)
    object_pk = text_filter("primary key of the object", max_length=64)


@extend_schema_view(
    list=extend_schema(summary="The audit trail (append-only, hash-chained)"),
    retrieve=extend_schema(summary="One audit entry"),
)
class AuditEntryViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Audit entries, newest first; filter by ``model`` and ``object_pk``. Auditors and admins."""

    read_roles = AUDIT_READERS
    serializer_class = AuditEntrySerializer
    queryset = AuditEntry.objects.all()

    def get_queryset(self):
        qs = AuditEntry.objects.order_by("-seq")
        if self.action != "list":
            return qs
        f = list_filters(AuditEntryListFilter, self.request.query_params)
        if f.get("model"):
            qs = qs.filter(model=f["model"])
        if f.get("object_pk"):
            qs = qs.filter(object_pk=f["object_pk"])
        return qs

    @extend_schema(parameters=[AuditEntryListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)
