"""A batch's and a device's own pages, and the non-conformance records."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from django.db.models import (
    BooleanField,
    Count,
    ExpressionWrapper,
    OuterRef,
    Q,
    Subquery,
)
from django.shortcuts import get_object_or_404

from dynerr_web.certification.models import Certificate
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import Disposition, NonConformance
from dynerr_web.registry.models import Device, ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun

from .common import _profile_label
from .figures import _device_counts, _groups_from, _labels, _run_counts, _summary_from
from .results import BatchDetail, BatchDevice, DeviceCertificate, DeviceHistory, DeviceRun
from .runs import _counting_q, _with_verdict, deciding_runs, tolerance_map
from .statement import _pass


def batch_detail(batch_id: int) -> BatchDetail:
    """A batch: every device with its deciding run, verdict and certificate."""
    batch = get_object_or_404(ProductionBatch.objects.select_related("device_model"), pk=batch_id)
    f = StatsFilter(batch=batch.pk)
    tol = tolerance_map(f)
    counts = _device_counts(f)
    groups = _groups_from(_pass(f, tol, points=1), tol, _labels(f))
    latest_cert = Certificate.objects.filter(
        run=OuterRef("pk"), state=Certificate.State.ISSUED
    ).order_by("-issued_at", "-id")
    runs: dict[int, Mapping[str, Any]] = {
        r["device_id"]: r
        for r in deciding_runs(f, tol)
        .annotate(
            cert_id=Subquery(latest_cert.values("id")[:1]),
            cert_number=Subquery(latest_cert.values("number")[:1]),
            cert_verdict=Subquery(latest_cert.values("verdict")[:1]),
        )
        .values(
            "id",
            "device_id",
            "tested_at",
            "bench__code",
            "operator__username",
            "profile__name",
            "profile__version",
            "sigma_deg",
            "mean_deg",
            "sigma_limit",
            "verdict",
            "verdict_source",
            "cert_id",
            "cert_number",
            "cert_verdict",
        )
    }
    devices = (
        Device.objects.filter(batch=batch)
        .annotate(n_runs=Count("bench_runs"))
        .order_by("serial")
        .values("id", "serial", "n_runs")
    )
    rows = []
    for d in devices:  # display rows: the figures above come from SQL aggregates
        r = runs.get(d["id"], {})
        rows.append(
            BatchDevice(
                device_id=d["id"],
                serial=d["serial"],
                runs=d["n_runs"],
                run_id=r.get("id"),
                tested_at=r.get("tested_at"),
                bench=r.get("bench__code") or "",
                operator=r.get("operator__username") or "",
                profile=_profile_label(r["profile__name"], r["profile__version"]) if r else "",
                sigma=r.get("sigma_deg"),
                mean=r.get("mean_deg"),
                sigma_limit=r.get("sigma_limit"),
                verdict=r.get("verdict"),
                verdict_source=r.get("verdict_source"),
                certificate_id=r.get("cert_id"),
                certificate_number=r.get("cert_number") or "",
                certificate_verdict=r.get("cert_verdict") or "",
            )
        )
    return BatchDetail(
        batch=batch, summary=_summary_from(groups, counts, _run_counts(f)), devices=tuple(rows)
    )


def device_history(device_id: int) -> DeviceHistory:
    """A device: every run (any state) with its verdict, and every certificate."""
    device = get_object_or_404(Device.objects.select_related("device_model", "batch"), pk=device_id)
    f = StatsFilter(device_model=device.device_model_id)
    tol = tolerance_map(f)
    deciding = deciding_runs(f, tol, devices=Q(device=device)).values("pk")
    runs = (
        _with_verdict(BenchRun.objects.filter(device=device), tol)
        .annotate(
            counts=ExpressionWrapper(_counting_q(), output_field=BooleanField()),
            deciding=ExpressionWrapper(Q(pk__in=deciding), output_field=BooleanField()),
        )
        .order_by("-tested_at", "-id")
        .values(
            "id",
            "tested_at",
            "bench__code",
            "operator__username",
            "profile__name",
            "profile__version",
            "method",
            "status",
            "sigma_deg",
            "mean_deg",
            "motion_valid",
            "bench_in_calibration",
            "counts",
            "deciding",
            "sigma_limit",
            "verdict",
        )
    )
    run_rows = tuple(
        DeviceRun(
            run_id=r["id"],
            tested_at=r["tested_at"],
            bench=r["bench__code"],
            operator=r["operator__username"],
            profile=_profile_label(r["profile__name"], r["profile__version"]),
            method=r["method"],
            status=r["status"],
            sigma=r["sigma_deg"],
            mean=r["mean_deg"],
            motion_valid=r["motion_valid"],
            bench_in_calibration=r["bench_in_calibration"],
            counts=bool(r["counts"]),
            deciding=bool(r["deciding"]),
            sigma_limit=r["sigma_limit"],
            verdict=r["verdict"] if r["counts"] else None,
        )
        for r in runs
    )
    certs = tuple(
        DeviceCertificate(
            certificate_id=c["id"],
            number=c["number"] or "",
            state=c["state"],
            verdict=c["verdict"],
            run_id=c["run_id"],
            tolerance=c["tolerance__name"],
            issued_at=c["issued_at"],
            revoked_at=c["revoked_at"],
        )
        for c in Certificate.objects.filter(run__device=device)
        .order_by("-issued_at", "-prepared_at", "-id")
        .values(
            "id",
            "number",
            "state",
            "verdict",
            "run_id",
            "tolerance__name",
            "issued_at",
            "revoked_at",
        )
    )
    verdict = next((r.verdict for r in run_rows if r.deciding), None)
    return DeviceHistory(device=device, runs=run_rows, certificates=certs, verdict=verdict)


def nonconformances(*, batch_id: int | None = None, open_only: bool = False, limit: int = 200):
    """Non-conformance records, newest first, with batch, model and people: one query."""
    qs = NonConformance.objects.select_related("batch__device_model", "opened_by", "disposition_by")
    if batch_id is not None:
        qs = qs.filter(batch_id=batch_id)
    if open_only:
        qs = qs.filter(disposition=Disposition.OPEN)
    return list(qs.order_by("-opened_at", "-id")[:limit])


def nonconformance(pk: int):
    """One non-conformance record (404 when none)."""
    return get_object_or_404(
        NonConformance.objects.select_related(
            "batch__device_model", "first_run", "opened_by", "disposition_by"
        ),
        pk=pk,
    )
