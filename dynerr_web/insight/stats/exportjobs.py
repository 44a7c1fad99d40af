"""A dashboard export written by a worker (:class:`~.models.StatsExport`).

The request validates the filter and records it (:func:`~.services.stats_export_request`);
the worker (:func:`export_dashboard`, task ``stats.export_dashboard``) computes the same tables
as the synchronous export (``exports.dashboard_tables`` of ``selectors.dashboard`` and
``selectors.device_rows``), writes the file and its SHA-256, and moves ``step`` on after each
of the three steps so the export's page shows where it is.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.http import QueryDict
from django.utils import timezone, translation

from analysis.errors import AnalysisError
from dynerr_web.core.jobs import run_job

from . import exports, selectors
from .filters import StatsFilter, StatsFilterForm
from .models import StatsExport

__all__ = ["WRITERS", "export_dashboard", "filter_of"]

#: The file writers by format (the synchronous exports use the same).
WRITERS: dict[str, Callable[[list[exports.Table]], str | bytes]] = {
    "csv": exports.to_csv,
    "xlsx": exports.to_xlsx,
}


class ExportFilterError(AnalysisError):
    """The stored filter no longer validates (a batch or model since deleted)."""

    code = "export_filter_invalid"


def filter_of(query: str) -> tuple[StatsFilterForm, StatsFilter | None]:
    """The bound filter form of a dashboard query string and its filter (None: invalid)."""
    form = StatsFilterForm(QueryDict(query) or None)
    if not form.is_bound:
        return form, StatsFilter()
    return form, form.to_filter() if form.is_valid() else None


def _step(export: StatsExport, n: int) -> None:
    # Outside any transaction (run_job's compute): the page sees each step at once.
    StatsExport.objects.filter(pk=export.pk).update(step=n)


def _compute(export: StatsExport) -> dict:
    with translation.override(export.language):
        form, f = filter_of(export.query)
        if f is None:
            raise ExportFilterError(
                "the dashboard filter no longer holds: "
                + "; ".join(f"{k}: {' '.join(str(m) for m in v)}" for k, v in form.errors.items())
            )
        dash = selectors.dashboard(f)
        _step(export, 1)
        devices = selectors.device_rows(f)
        _step(export, 2)
        tables = exports.dashboard_tables(dash, labels=export.labels, devices=devices)
        written = WRITERS[export.fmt](tables)
    # CSV is text: encoded as the synchronous export's HttpResponse sends it
    data = written.encode("utf-8") if isinstance(written, str) else written
    stamp = timezone.now().strftime("%Y%m%d-%H%M%S")
    name = default_storage.save(
        f"exports/stats/dynerr-stats-{export.pk}-{stamp}.{export.fmt}", ContentFile(data)
    )
    return {
        "name": name,
        "sha256": hashlib.sha256(data).hexdigest(),
        "size": len(data),
        "rows": sum(len(t.rows) for t in tables),
    }


def _write(export: StatsExport, value: dict) -> list[str]:
    export.file.name = value["name"]
    export.sha256 = value["sha256"]
    export.size_bytes = value["size"]
    export.rows = value["rows"]
    export.step = export.steps
    return ["file", "sha256", "size_bytes", "rows", "step"]


def export_dashboard(export_id: int) -> StatsExport:
    """Write export `export_id` once (idempotent, :func:`~dynerr_web.core.jobs.run_job`)."""
    return run_job(StatsExport, export_id, compute=_compute, write=_write)
