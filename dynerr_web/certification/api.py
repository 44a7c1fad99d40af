"""API of certificates and tolerances.

``GET /api/v1/certificates/`` (filters ``state``, ``verdict``, ``year``, ``q``, ``device``,
``device_model``), ``GET /api/v1/certificates/{number}/`` (a number, or the id of a draft),
``GET /api/v1/certificates/{number}/pdf`` (the signed PDF, byte for byte);
``POST /api/v1/certificates/issue/`` prepares a draft (QA), ``POST …/{id}/sign/`` signs it
(a QA lead re-entering their password), ``POST …/{number}/revoke/`` revokes (QA lead,
password, reason). ``GET /api/v1/tolerances/`` lists tolerances.
"""

from __future__ import annotations

from django.core.exceptions import ObjectDoesNotExist
from django.http import FileResponse
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiResponse, extend_schema, extend_schema_view
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import NotFound
from rest_framework.response import Response

from dynerr_web.core.api import lookup
from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import EVERYONE
from dynerr_web.rawfiles.integrity import IntegrityFailure
from dynerr_web.testing.benchruns.downloads import integrity_error_json, integrity_error_payload
from dynerr_web.testing.benchruns.models import BenchRun

from . import selectors, services
from .models import Certificate, Tolerance
from .serializers import (
    CertificateListFilter,
    CertificateListSerializer,
    CertificatePrepareInput,
    CertificateRevokeInput,
    CertificateSerializer,
    CertificateSignInput,
    ToleranceListFilter,
    ToleranceSerializer,
)

__all__ = ["CertificatePdfNoSlash", "CertificateViewSet", "ToleranceViewSet"]


class CertificateViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Certificates. Everyone reads; QA prepares; a QA lead signs and revokes."""

    read_roles = EVERYONE
    action_roles = {
        "issue": services.PREPARE_ROLES,
        "sign": services.SIGN_ROLES,
        "revoke": services.REVOKE_ROLES,
    }
    lookup_field = "ref"
    lookup_value_regex = r"DE-\d{4}-\d{6}|\d+"
    queryset = Certificate.objects.all()

    def get_serializer_class(self):
        return CertificateListSerializer if self.action == "list" else CertificateSerializer

    def get_queryset(self):
        filters = (
            list_filters(CertificateListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
        return selectors.certificate_list(filters=filters)

    @extend_schema(parameters=[CertificateListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    def get_serializer_context(self):
        # A read of one certificate audits a failed MAC (once per certificate and code).
        return {**super().get_serializer_context(), "audit_integrity": self.action == "retrieve"}

    @extend_schema(
        responses={
            200: CertificateSerializer,
            409: OpenApiResponse(
                description="The record or its standing was changed in the database without "
                "the lab's key (code certificate_mac_mismatch or certificate_state_mac_mismatch); "
                "the stored record is under `record`, not to be relied on."
            ),
        }
    )
    def retrieve(self, request, *args, **kwargs):
        cert = self.get_object()
        check = services.certificate_mac_failure(cert) if cert.is_final else None
        data = CertificateSerializer(cert, context=self.get_serializer_context()).data
        if check is None:
            return Response(data)
        body, code = integrity_error_payload([check])
        return Response({**body, "record": data}, status=code)

    def get_object(self):
        ref = str(self.kwargs["ref"])
        try:
            if ref.isdigit():
                return selectors.certificate_get(pk=int(ref))
            return selectors.certificate_by_number(number=ref)
        except ObjectDoesNotExist:
            raise NotFound(f"No certificate {ref}.") from None

    @extend_schema(
        responses={(200, "application/pdf"): OpenApiTypes.BINARY},
        summary="The signed PDF of an issued or revoked certificate",
    )
    @action(detail=True, methods=["get"], url_path="pdf")
    def pdf(self, request, ref=None):
        cert = self.get_object()
        if not cert.is_final:
            raise NotFound("A draft has no PDF.")
        try:
            fh = services.certificate_pdf_open(certificate=cert, user=request.user, via="api")
        except IntegrityFailure as exc:
            return integrity_error_json(exc)
        suffix = "-REVOKED" if cert.state == Certificate.State.REVOKED else ""
        resp = FileResponse(
            fh,
            as_attachment=True,
            filename=f"{cert.number}{suffix}.pdf",
            content_type="application/pdf",
        )
        resp["X-Content-SHA256"] = cert.pdf_sha256
        resp["X-Certificate-State"] = cert.state
        return resp

    @extend_schema(
        request=CertificatePrepareInput,
        responses={
            201: CertificateSerializer,
            400: OpenApiResponse(description="A condition fails; the messages say which."),
        },
        summary="Prepare a draft certificate for a finished run",
    )
    @action(detail=False, methods=["post"], url_path="issue")
    def issue(self, request):
        inp = CertificatePrepareInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        run = lookup(BenchRun.objects.all(), "run", d["run"])
        tolerance = lookup(Tolerance.objects.all(), "tolerance", d["tolerance"])
        supersedes = (
            lookup(Certificate.objects.all(), "supersedes", d["supersedes"], "number")
            if d["supersedes"]
            else None
        )
        cert = services.certificate_prepare(
            run=run,
            tolerance=tolerance,
            prepared_by=request.user,
            remarks=d["remarks"],
            supersedes=supersedes,
        )
        return Response(CertificateSerializer(cert).data, status=status.HTTP_201_CREATED)

    @extend_schema(
        request=CertificateSignInput,
        responses={200: CertificateSerializer},
        summary="Review and sign a draft (QA lead, password re-entered)",
    )
    @action(detail=True, methods=["post"], url_path="sign")
    def sign(self, request, ref=None):
        inp = CertificateSignInput(data=request.data)
        inp.is_valid(raise_exception=True)
        cert = services.certificate_sign(
            certificate=self.get_object(),
            signer=request.user,
            password=inp.validated_data["password"],
            function=inp.validated_data["function"],
        )
        return Response(CertificateSerializer(selectors.certificate_get(pk=cert.pk)).data)

    @extend_schema(
        request=CertificateRevokeInput,
        responses={200: CertificateSerializer},
        summary="Revoke an issued certificate (QA lead, password, reason)",
    )
    @action(detail=True, methods=["post"], url_path="revoke")
    def revoke(self, request, ref=None):
        inp = CertificateRevokeInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        cert, replacement = services.certificate_revoke(
            certificate=self.get_object(),
            actor=request.user,
            password=d["password"],
            reason=d["reason"],
            prepare_replacement=d["prepare_replacement"],
        )
        data = CertificateSerializer(selectors.certificate_get(pk=cert.pk)).data
        if replacement is not None:
            data["replacement_id"] = replacement.pk
        return Response(data)


@extend_schema_view(pdf=extend_schema(exclude=True))
class CertificatePdfNoSlash(CertificateViewSet):
    """``…/{number}/pdf`` without the trailing slash: the same PDF (kept out of the schema)."""


class ToleranceViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Tolerances (read-only here; leads define them on the Tolerances page)."""

    read_roles = EVERYONE
    serializer_class = ToleranceSerializer
    queryset = Tolerance.objects.all()

    def get_queryset(self):
        filters = (
            list_filters(ToleranceListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
        return selectors.tolerance_list(filters=filters)

    @extend_schema(parameters=[ToleranceListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)
