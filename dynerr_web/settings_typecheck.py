"""The settings mypy's Django plugin loads (pyproject.toml [tool.django-stubs]).

`dynerr_web.settings` refuses to import under the default DYNERR_ENV=prod without secrets, and
a plain `.venv/bin/mypy` must run with no environment set. The "test" defaults need nothing
and touch no files (no filesystem broker directories); an explicitly set DYNERR_ENV wins.
Never used to serve or test anything.
"""

import os

os.environ.setdefault("DYNERR_ENV", "test")

from dynerr_web.settings import *  # noqa: F403
