"""API serializers of certificates and tolerances: inputs validate, outputs render."""

from __future__ import annotations

from typing import TYPE_CHECKING

from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from dynerr_web.core.filters import (
    ListFilter,
    bool_filter,
    choice_filter,
    date_filter,
    id_filter,
    text_filter,
)

from .models import Certificate, DecisionRule, Tolerance, Verdict

if TYPE_CHECKING:
    from dynerr_web.lab.seastates.models import SeaStateProfile
    from dynerr_web.registry.models import DeviceModel

__all__ = [
    "CertificateListFilter",
    "CertificateListSerializer",
    "CertificatePrepareInput",
    "CertificateRevokeInput",
    "CertificateSerializer",
    "CertificateSignInput",
    "ToleranceListFilter",
    "ToleranceSerializer",
]


class ToleranceSerializer(serializers.ModelSerializer):
    device_model: serializers.StringRelatedField[DeviceModel] = serializers.StringRelatedField()
    device_model_id = serializers.IntegerField()
    profile: serializers.StringRelatedField[SeaStateProfile] = serializers.StringRelatedField()
    profile_id = serializers.IntegerField()
    decision_rule = serializers.ChoiceField(choices=DecisionRule.choices)

    class Meta:
        model = Tolerance
        fields = [
            "id",
            "name",
            "device_model",
            "device_model_id",
            "profile",
            "profile_id",
            "preset",
            "source_clause",
            "sigma_limit_deg",
            "sigma_factor",
            "comparison_note",
            "mean_limit_deg",
            "band_lo_hz",
            "band_hi_hz",
            "band_sigma_limit_deg",
            "decision_rule",
            "active",
            "created_at",
            "fixed_at",
        ]


class CertificateIntegritySerializer(serializers.Serializer):
    """Whether the record and its standing still carry the lab's key (no file is read)."""

    ok = serializers.BooleanField()
    code = serializers.CharField(allow_null=True)
    detail = serializers.CharField(allow_null=True)


def certificate_integrity_data(cert: Certificate, *, audit: bool) -> dict:
    """``{"ok", "code", "detail"}`` of the certificate's two MACs (record, standing): a
    client never reads a rewritten "issued" or "revoked" as genuine."""
    from .services import certificate_mac_failure

    check = certificate_mac_failure(cert, audit=audit) if cert.is_final else None
    if check is None:
        return {"ok": True, "code": None, "detail": None}
    return {"ok": False, "code": check.code, "detail": check.message()}


class CertificateListSerializer(serializers.ModelSerializer):
    serial = serializers.CharField(source="run.device.serial")
    device_model = serializers.CharField(source="run.device.device_model.__str__")
    sigma_deg = serializers.FloatField(source="run.sigma_deg", allow_null=True)
    tolerance = serializers.CharField(source="tolerance.name")
    supersedes = serializers.CharField(source="supersedes.number", allow_null=True, default=None)
    verify_url = serializers.SerializerMethodField()
    integrity = serializers.SerializerMethodField()

    class Meta:
        model = Certificate
        fields = [
            "id",
            "number",
            "state",
            "verdict",
            "run",
            "serial",
            "device_model",
            "sigma_deg",
            "tolerance",
            "issued_at",
            "signed_name",
            "pdf_sha256",
            "revoked_at",
            "supersedes",
            "verify_url",
            "integrity",
        ]

    def get_verify_url(self, obj) -> str:
        return obj.verify_url()

    @extend_schema_field(CertificateIntegritySerializer)
    def get_integrity(self, obj) -> dict:
        return certificate_integrity_data(obj, audit=bool(self.context.get("audit_integrity")))


class CertificateSerializer(CertificateListSerializer):
    superseded_by = serializers.SerializerMethodField()
    prepared_by = serializers.CharField(source="prepared_by.get_username")
    signed_by = serializers.CharField(
        source="signed_by.get_username", allow_null=True, default=None
    )

    class Meta(CertificateListSerializer.Meta):
        fields = [
            *CertificateListSerializer.Meta.fields,
            "prepared_by",
            "prepared_at",
            "signed_by",
            "signed_at",
            "signature_meaning",
            "record_sha256",
            "signature_hash",
            "signing_cert_sha256",
            "revoke_reason",
            "superseded_by",
            "decision",
            "figures",
        ]

    def get_superseded_by(self, obj) -> str | None:
        nxt = (
            Certificate.objects.filter(supersedes=obj)
            .exclude(state=Certificate.State.DISCARDED)
            .first()
        )
        return None if nxt is None else (nxt.number or f"draft {nxt.pk}")


class CertificatePrepareInput(serializers.Serializer):
    run = serializers.IntegerField(help_text="Bench run id (finished).")
    tolerance = serializers.IntegerField(help_text="Tolerance id (the run's model and profile).")
    remarks = serializers.CharField(required=False, allow_blank=True, default="")
    supersedes = serializers.CharField(
        required=False,
        allow_blank=True,
        default="",
        help_text="Number of a revoked certificate it replaces.",
    )


class CertificateSignInput(serializers.Serializer):
    password = serializers.CharField(
        trim_whitespace=False, write_only=True, help_text="The signer's own password, re-entered."
    )
    function = serializers.CharField(
        max_length=120,
        required=False,
        default="",
        allow_blank=True,
        help_text="The signatory's function printed under the signature (ISO/IEC 17025 "
        '§7.8.2.1 o); default "Quality assurance lead".',
    )


class CertificateRevokeInput(serializers.Serializer):
    reason = serializers.CharField(max_length=2000)
    password = serializers.CharField(trim_whitespace=False, write_only=True)
    prepare_replacement = serializers.BooleanField(required=False, default=False)


class CertificateListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/certificates/``."""

    state = choice_filter(Certificate.State, "certificate state")
    verdict = choice_filter(Verdict, "verdict")
    year = serializers.IntegerField(
        required=False, min_value=1900, max_value=9999, help_text="year of the certificate number"
    )
    q = text_filter("number or serial contains")
    device = id_filter("device")
    device_model = id_filter("device model")
    tolerance = id_filter("tolerance")
    run = id_filter("bench run")
    issued_from = date_filter("issued on or after this day (YYYY-MM-DD)")
    issued_to = date_filter("issued on or before this day (YYYY-MM-DD)")


class ToleranceListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/tolerances/`` and of the Tolerances page."""

    device_model = id_filter("device model")
    profile = id_filter("sea-state profile")
    active = bool_filter("only active (true) or only retired (false) tolerances")
    preset = text_filter("preset name", max_length=60)
