"""Deterministic (one sine at a time) series: cells from names, create, analyse."""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

import analysis
from analysis import deterministic as adet
from analysis.errors import AnalysisError
from analysis.options import AnalysisOptions
from dynerr_web.core import idempotency
from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import (  # heartbeat, send_task_*: re-exported (tests patch them here)
    run_job,
    send_task_on_commit,
)
from dynerr_web.core.refusals import refusal_error
from dynerr_web.core.versions import software_versions
from dynerr_web.lab.benches.models import Bench
from dynerr_web.rawfiles.local import raw_file_local_path
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import (
    store_spooled,
    stored_files_guard,
)
from dynerr_web.rawfiles.uploads import Spool, Spooled
from dynerr_web.registry.models import Device
from dynerr_web.testing.benchruns.models import (
    DeterministicSeries,
    HarmonicRun,
    Status,
)

from .options import _quantity, clean_tested_at
from .uploads import read_pair, replayed

# ---- deterministic series ---------------------------------------------------------------------

_NUM = r"(\d+(?:[.,p]\d+)?)"
_HEADER_AMP = re.compile(r"amp(?:litude)?(?:_deg)?\s*[=:]\s*" + _NUM, re.IGNORECASE)
_HEADER_PER = re.compile(r"period(?:_s)?\s*[=:]\s*" + _NUM, re.IGNORECASE)


def _num(text: str) -> float:
    return float(text.replace(",", ".").replace("p", "."))


def harmonic_cell_from_name(name: str, first_line: str = "") -> tuple[float, float]:
    """Amplitude (°) and period (s) of a harmonic run from its file name or header.

    File names like ``A5_T7.csv``, ``amp5_per7.csv``, ``A2.5_T10s.nmea``; or a first line
    such as ``# amplitude_deg=5 period_s=7``.

    Raises
    ------
    ValidationError
        When neither names the cell.
    """
    # The file-name grammar is the CLI's (analysis.deterministic.harmonic_cell_from_name).
    amp, per = adet.harmonic_cell_from_name(Path(name).name)
    if amp is not None and per is not None:
        return amp, per
    ma, mp = _HEADER_AMP.search(first_line or ""), _HEADER_PER.search(first_line or "")
    if ma and mp:
        return _num(ma.group(1)), _num(mp.group(1))
    raise ValidationError(
        _(
            "%(name)s: cannot tell the amplitude and period of this harmonic run "
            "(name the file like A5_T7.csv for ±5° and 7 s, or start it with "
            "'# amplitude_deg=5 period_s=7')."
        )
        % {"name": name},
        code="harmonic_name_unreadable",
    )


def _first_line(path: Path) -> str:
    with path.open("rb") as fh:
        return fh.readline(500).decode("utf-8", "replace")


def deterministic_series_create(
    *,
    device: Device,
    bench: Bench,
    operator,
    files,
    heading: bool | None = None,
    tested_at: dt.datetime | None = None,
    idempotency_key: str | None = None,
) -> DeterministicSeries:
    """Accept a series of harmonic runs (several logs, or one zip of them).

    Each log holds time, bench reference and device columns of one harmonic run; its amplitude
    and period come from the file name or its first line (:func:`harmonic_cell_from_name`).
    Every file is read before anything is stored. A retry with the same `idempotency_key`
    and the same files returns the first series (as :func:`bench_run_create` does).

    Raises
    ------
    ValidationError
        For a file the reader refuses (its message), an unnamed cell, or two files for one cell.
    """
    files = list(files or [])
    if not files:
        raise ValidationError(
            {
                "files": ValidationError(
                    _("Upload at least one harmonic log (or one zip)."), code="no_harmonic_log"
                )
            }
        )
    if heading is None:
        heading = device.device_model.device_type.is_heading
    key = idempotency.clean_key(idempotency_key)
    tested_at = clean_tested_at(tested_at)
    with Spool() as spool:
        spooled: list[Spooled] = []
        for f in files:
            sp = spool.add(f)
            if sp.name.lower().endswith(".zip"):
                spooled.extend(spool.add_zip(sp))
            else:
                spooled.append(sp)
        fp = idempotency.fingerprint(
            "series", device.pk, bench.pk, heading, sorted(sp.sha256 for sp in spooled)
        )
        scope = {
            "user": operator,
            "scope": "benchruns.deterministicseries",
            "key": key,
            "fingerprint": fp,
        }
        earlier = replayed(DeterministicSeries, **scope)
        if earlier is not None:
            return earlier
        cells: dict[tuple[float, float], Spooled] = {}
        for sp in spooled:
            cell = harmonic_cell_from_name(sp.name, _first_line(sp.path))
            if cell in cells:
                raise ValidationError(
                    {
                        "files": ValidationError(
                            _("%(a)s and %(b)s are both the run ±%(amp)g° T=%(per)g s.")
                            % {"a": cells[cell].name, "b": sp.name, "amp": cell[0], "per": cell[1]},
                            code="harmonic_duplicate",
                        )
                    }
                )
            try:
                read_pair(
                    sp.path,
                    None,
                    quantity=_quantity(device),
                    heading=heading,
                    options=AnalysisOptions(),
                )
            except AnalysisError as err:
                raise ValidationError({"files": refusal_error(err)}) from err
            cells[cell] = sp

        try:
            with stored_files_guard() as created, audit_context(actor=operator):
                series = _series_store(
                    cells,
                    created,
                    device=device,
                    bench=bench,
                    operator=operator,
                    tested_at=tested_at,
                    heading=heading,
                )
                idempotency.claim(**scope, object_id=series.pk)
        except idempotency.IdempotencyConflict:
            return replayed(DeterministicSeries, **scope)
    return series


def _series_store(cells, created, *, device, bench, operator, tested_at, heading):
    """Store the series, its files and cells (inside the caller's transaction)."""
    series = DeterministicSeries(
        device=device,
        bench=bench,
        operator=operator,
        tested_at=tested_at,
        heading=heading,
        status=Status.QUEUED,
    )
    series.full_clean()
    series.save()
    for (amp, per), sp in sorted(cells.items()):
        raw = store_spooled(sp, role=RawFile.Role.HARMONIC_LOG, user=operator, created=created)
        cell = HarmonicRun(
            series=series, amplitude_deg=amp, period_s=per, raw_file=raw, file_name=sp.name
        )
        cell.full_clean()
        cell.save()
    send_task_on_commit("benchruns.analyse_series", series.pk)
    return series


def deterministic_series_analyse(*, series_id: int) -> DeterministicSeries:
    """Fit the sine to each harmonic run and build the amplitude × period table. Idempotent."""
    return run_job(
        DeterministicSeries,
        series_id,
        compute=_series_compute,
        write=_series_write,
        queryset=DeterministicSeries.objects.select_related("device__device_model__device_type"),
    )


def _series_compute(series: DeterministicSeries):
    """The sine fit of each harmonic run and the table (outside any transaction)."""
    cells = list(series.runs.select_related("raw_file").order_by("amplitude_deg", "period_s"))
    fits = []
    for cell in cells:
        with raw_file_local_path(cell.raw_file, name=cell.name) as path:
            pair, _ = read_pair(
                path,
                None,
                quantity=_quantity(series.device),
                heading=series.heading,
                options=AnalysisOptions(),
            )
        fits.append(
            adet.harmonic_run(
                pair.t,
                pair.x,
                pair.y,
                period_s=cell.period_s,
                amplitude_deg=cell.amplitude_deg,
                heading=series.heading,
                source=cell.name,
            )
        )
    return cells, fits, adet.deterministic_table(fits).to_dict()


def _series_write(series: DeterministicSeries, value) -> list[str]:
    cells, fits, table = value
    for cell, fit in zip(cells, fits, strict=True):
        cell.rms_error_deg = float(fit.rms_error_deg)
        cell.gain = float(fit.gain)
        cell.phase_lag_deg = float(fit.phase_lag_deg)
        cell.save(update_fields=["rms_error_deg", "gain", "phase_lag_deg"])
    series.table = {**table, "software": software_versions()}
    series.analysis_version = analysis.__version__
    return ["table", "analysis_version"]
