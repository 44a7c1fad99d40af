"""Writes for bench runs, raw files and deterministic series, and the analysis the workers run.

The request path (:func:`bench_run_create`) reads the uploaded logs with the analysis readers
*before* anything is stored, so a bad file is refused with the reader's message (file, line,
what was expected) and leaves no row and no file behind. The worker path
(:func:`bench_run_analyse`) is idempotent and writes its result in one transaction.

One module per concern: ``options`` (the analysis options, checked by
:class:`analysis.options.AnalysisOptions`, its refusals in the web's words; the test time),
``uploads`` (checks before anything is stored, the pair read), ``environment`` (a run's recorded
environment), ``create`` (the request path), ``analyse`` (the worker path) and
``deterministic`` (one-sine series). Callers import from this package.
"""

from __future__ import annotations

from analysis.estimators import ESTIMATORS
from dynerr_web.core.jobs import heartbeat, send_task_now, send_task_on_commit

from .analyse import bench_run_analyse, bench_run_requeue_stale, canonical_sha256
from .create import bench_run_check, bench_run_create, bench_run_justify_shared_log
from .deterministic import (
    deterministic_series_analyse,
    deterministic_series_create,
    harmonic_cell_from_name,
)
from .environment import bench_run_record_environment
from .options import check_run_options, clean_tested_at, option_error, option_text, run_options
from .uploads import log_preview, read_pair, read_pair_records, replayed

__all__ = [
    "ESTIMATORS",
    "bench_run_analyse",
    "bench_run_check",
    "bench_run_create",
    "bench_run_justify_shared_log",
    "bench_run_record_environment",
    "bench_run_requeue_stale",
    "canonical_sha256",
    "check_run_options",
    "clean_tested_at",
    "deterministic_series_analyse",
    "deterministic_series_create",
    "harmonic_cell_from_name",
    "heartbeat",
    "log_preview",
    "option_error",
    "option_text",
    "read_pair",
    "read_pair_records",
    "replayed",
    "run_options",
    "send_task_now",
    "send_task_on_commit",
]
