"""Write requirements.lock (``name==version --hash=sha256:…``) from a ``pip install --report``.

Usage (see the header of requirements.lock)::

    python deploy/lock_from_report.py report.json > requirements.lock
"""

from __future__ import annotations

import json
import sys

HEADER = """\
# Runtime dependencies of the image, pinned with their SHA-256 (pip install --require-hashes).
# Made from requirements.txt for CPython 3.11 on Linux x86_64 (the image's python:3.11-slim),
# at the versions the test suite ran on:
#   pip freeze > constraints.txt
#   pip install --dry-run --ignore-installed --report report.json \\
#       -r requirements.txt -c constraints.txt
#   python deploy/lock_from_report.py report.json > requirements.lock
# Regenerate it whenever requirements.txt changes (deploy/check_compose.py checks they agree).
"""


def main(path: str) -> str:
    with open(path) as fh:
        report = json.load(fh)
    lines = []
    for item in sorted(report["install"], key=lambda i: i["metadata"]["name"].lower()):
        meta, info = item["metadata"], item["download_info"]
        digest = info.get("archive_info", {}).get("hashes", {}).get("sha256")
        if not digest:
            raise SystemExit(f"{meta['name']}: no sha256 in the report ({info.get('url')})")
        lines.append(f"{meta['name']}=={meta['version']} \\\n    --hash=sha256:{digest}")
    return HEADER + "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(main(sys.argv[1]))
