"""Healthcheck of Celery beat: its schedule file was written within the last N seconds.

Usage: ``python deploy/beat_healthcheck.py /var/lib/dynerr/celerybeat-schedule 900``. The
shelve behind the schedule may be one file or several (``.db``, or ``.dat``/``.dir``/``.bak``
with dbm.dumb); the newest of them counts. Exit 0 healthy, 1 stale or missing.
"""

from __future__ import annotations

import glob
import os
import sys
import time


def age_seconds(path: str) -> float | None:
    files = [p for p in glob.glob(glob.escape(path) + "*") if os.path.isfile(p)]
    if not files:
        return None
    return time.time() - max(os.path.getmtime(p) for p in files)


def main(argv: list[str]) -> int:
    path, limit = argv[1], float(argv[2]) if len(argv) > 2 else 900.0
    age = age_seconds(path)
    if age is None:
        print(f"{path}: no schedule file", file=sys.stderr)
        return 1
    if age > limit:
        print(f"{path}: last written {age:.0f} s ago (> {limit:.0f} s)", file=sys.stderr)
        return 1
    print(f"{path}: written {age:.0f} s ago")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
