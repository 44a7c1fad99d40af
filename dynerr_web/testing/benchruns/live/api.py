"""The append API of a run in progress (a bench controller with its token).

``POST /api/v1/live-runs/`` opens one (device serial, bench, program or profile, source);
``POST /api/v1/live-runs/{id}/samples/`` appends the next chunk of a stream with its sequence
number (``seq`` and ``stream`` as query parameters or headers ``X-Seq``/``X-Stream``, the
body the bytes as received); ``GET …/state/`` is the live state; ``POST …/stop/`` stops it.
A chunk answers 201 when stored, 200 when it was stored before with the same bytes (a resend
after a dropped connection: stored once), 409 ``{code: seq_gap | seq_conflict |
not_recording, expected_seq}`` otherwise.
"""

from __future__ import annotations

from django.core.exceptions import ValidationError
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, OpenApiResponse, extend_schema
from rest_framework import mixins, serializers, viewsets
from rest_framework.decorators import action
from rest_framework.parsers import BaseParser
from rest_framework.response import Response

from dynerr_web.core.api import lookup
from dynerr_web.core.roles import EVERYONE, QA
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram
from dynerr_web.registry.services import device_resolve

from ..api import _profile
from .models import LiveRun, Stream
from .services import live_chunk_append, live_run_start, live_run_stop
from .views import state_payload

__all__ = ["LiveRunViewSet"]


class _Octets(BaseParser):
    """The body as bytes, whatever its media type says (the chunk is kept as received)."""

    media_type = "*/*"

    def parse(self, stream, media_type=None, parser_context=None):
        return stream.read() if stream is not None else b""


class LiveRunSerializer(serializers.ModelSerializer):
    class Meta:
        model = LiveRun
        fields = ["id", "state", "device", "bench", "program", "profile", "source", "run",
                  "verdict", "decision", "error", "created_at", "stopped_at",
                  "lines_lost", "duplicates_dropped", "lines_reordered"]  # fmt: skip
        read_only_fields = fields


class LiveRunCreateInput(serializers.Serializer):
    device = serializers.CharField(help_text="serial number")
    device_model = serializers.CharField(required=False, allow_blank=True)
    bench = serializers.CharField(help_text="bench code")
    program = serializers.CharField(required=False, allow_blank=True)
    profile = serializers.CharField(required=False, allow_blank=True)
    source_id = serializers.CharField(
        required=False,
        allow_blank=True,
        max_length=32,
        help_text="IEC 61162-450 source identifier (tag block s:) of its UDP/TCP sentences",
    )
    params = serializers.JSONField(required=False)
    sigma_limit_deg = serializers.FloatField(
        required=False,
        help_text="the tolerance on k·σ, deg: the run may stop once its verdict is certain "
        "(the sequential design is fixed now, before any sample)",
    )
    mean_limit_deg = serializers.FloatField(required=False, help_text="tolerance on |mean|, deg")
    k = serializers.FloatField(required=False, default=2.0)
    rule = serializers.ChoiceField(choices=["guarded", "non_binary"], default="guarded")
    duration_s = serializers.FloatField(
        required=False, help_text="planned run, s (default the program's duration)"
    )


_SEQ = OpenApiParameter("seq", int, required=True, description="chunk number from 0")
_STREAM = OpenApiParameter("stream", str, enum=list(Stream.values), description="default log")


class LiveRunViewSet(mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Live runs: QA operators, leads and admins open, feed and stop them; everyone reads."""

    read_roles = EVERYONE
    write_roles = QA
    queryset = LiveRun.objects.select_related(
        "device__device_model__device_type", "bench", "program", "profile", "operator"
    )
    serializer_class = LiveRunSerializer

    @extend_schema(request=LiveRunCreateInput, responses={201: LiveRunSerializer})
    def create(self, request):
        inp = LiveRunCreateInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        device = device_resolve(serial=d["device"], device_model=d.get("device_model") or None)
        bench = lookup(Bench.objects.all(), "bench", d["bench"], "code")
        program = (
            lookup(BenchProgram.objects.select_related("profile"), "program", d["program"], "code")
            if d.get("program")
            else None
        )
        live = live_run_start(
            device=device,
            bench=bench,
            operator=request.user,
            program=program,
            profile=_profile(d["profile"]) if d.get("profile") else None,
            params=d.get("params") or None,
            source=d.get("source_id", ""),
            decision=_decision(d),
        )
        return Response(LiveRunSerializer(live).data, status=201)

    @extend_schema(
        request={"application/octet-stream": OpenApiTypes.BINARY},
        parameters=[_SEQ, _STREAM],
        responses={
            201: OpenApiResponse(OpenApiTypes.OBJECT, description="stored"),
            200: OpenApiResponse(OpenApiTypes.OBJECT, description="stored before (a resend)"),
            409: OpenApiResponse(OpenApiTypes.OBJECT, description="{code, detail, expected_seq}"),
        },
        summary="Append the next chunk of a stream of a run in progress",
    )
    @action(detail=True, methods=["post"], url_path="samples", parser_classes=[_Octets])
    def samples(self, request, pk=None):
        live = self.get_object()
        raw_seq = request.query_params.get("seq", request.headers.get("X-Seq"))
        stream = request.query_params.get("stream", request.headers.get("X-Stream")) or Stream.LOG
        try:
            seq = int(str(raw_seq))
            if seq < 0:
                raise ValueError
        except ValueError:
            return Response(
                {"code": "seq_required", "detail": "give seq, an integer ≥ 0"}, status=400
            )
        try:
            receipt = live_chunk_append(
                live=live, seq=seq, data=request.data or b"", stream=stream, user=request.user
            )
        except ValidationError as err:
            code = err.code or "refused"
            status = 409 if code in ("seq_gap", "seq_conflict", "not_recording") else 400
            return Response(
                {"code": code, "detail": " ".join(err.messages), **getattr(err, "live_params", {})},
                status=status,
            )
        return Response(receipt.to_dict(), status=200 if receipt.duplicate else 201)

    @extend_schema(responses={200: OpenApiTypes.OBJECT}, summary="The live state (σ, ν, motion…)")
    @action(detail=True, methods=["get"], url_path="state")
    def state(self, request, pk=None):
        return Response(state_payload(self.get_object()))

    @extend_schema(request=None, responses={200: LiveRunSerializer}, summary="Stop the run")
    @action(detail=True, methods=["post"], url_path="stop")
    def stop(self, request, pk=None):
        live = live_run_stop(
            live=self.get_object(), user=request.user, reason=str(request.data.get("reason", ""))
        )
        return Response(LiveRunSerializer(live).data)


def _decision(d: dict) -> dict | None:
    """The stopping rule's keywords of :func:`live_run_start` from the input (None: none)."""
    if d.get("sigma_limit_deg") is None:
        return None
    out = {"sigma_limit_deg": d["sigma_limit_deg"], "k": d["k"], "rule": d["rule"]}
    for name in ("mean_limit_deg", "duration_s"):
        if d.get(name) is not None:
            out[name] = d[name]
    return out
