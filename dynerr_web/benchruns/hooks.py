"""What a bench run asks of the apps above it (connected in their ``AppConfig.ready()``).

* ``bench_in_calibration_hook``: ``fn(bench=, on=) -> bool``; a run's bench counts as in
  calibration on the test date only if its own interval holds and every connected function
  says True (``dynerr_web.standards``: every reference standard in use on the bench).
* ``run_created_hook``: ``fn(run=)``, called in the transaction that records a run, after the
  run is saved (``dynerr_web.standards`` freezes the run's reference standards and their
  calibration certificates).
"""

from __future__ import annotations

import datetime as dt

from dynerr_web.core.hooks import Hook

__all__ = [
    "bench_in_calibration_hook",
    "run_created",
    "run_created_hook",
    "standards_in_calibration",
]

bench_in_calibration_hook = Hook("benchruns.bench_in_calibration")
run_created_hook = Hook("benchruns.run_created")


def standards_in_calibration(*, bench, on: dt.date) -> bool:
    """Every connected function says the bench's standards were in calibration on ``on``."""
    return all(fn(bench=bench, on=on) for fn in bench_in_calibration_hook)


def run_created(*, run) -> None:
    """Tell the connected apps that ``run`` was recorded."""
    for fn in run_created_hook:
        fn(run=run)
