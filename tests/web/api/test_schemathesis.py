"""Schemathesis over the whole API: generated requests (bounded) never get a 500 and every
response matches the OpenAPI schema drf-spectacular publishes.

Truth: the schema itself (status codes, content types, response bodies, headers) — each
generated case is checked with schemathesis' own checks. The app runs in-process through its
WSGI handler, on the test database, as an administrator with a token (every operation is
reachable), over a small world of one of everything.
"""

from __future__ import annotations

import os

import pytest

schemathesis = pytest.importorskip("schemathesis")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi import checks as oa  # noqa: E402

CHECKS = [
    not_a_server_error,
    oa.status_code_conformance,
    oa.content_type_conformance,
    oa.response_schema_conformance,
    oa.response_headers_conformance,
]
# Per operation (bounded: the whole run stays within minutes on CI).
MAX_EXAMPLES = int(os.environ.get("DYNERR_SCHEMATHESIS_EXAMPLES", "10"))


@pytest.fixture
def api(db, world, settings):
    from django.core.wsgi import get_wsgi_application
    from drf_spectacular.generators import SchemaGenerator
    from rest_framework.authtoken.models import Token

    from dynerr_web.core import roles
    from tests.web import factories as F

    settings.ALLOWED_HOSTS = ["*"]
    settings.REST_FRAMEWORK = {
        **settings.REST_FRAMEWORK,
        "DEFAULT_THROTTLE_RATES": {"verify": "100000/minute"},
    }
    loaded = schemathesis.openapi.from_dict(SchemaGenerator().get_schema(request=None, public=True))
    loaded.app = get_wsgi_application()
    token = Token.objects.create(user=F.make_user(role=roles.ADMIN)).key
    # As Django's test client does: the WSGI handler must not close the test's connection
    # (inside the test's transaction) at the end of each request.
    from django.core import signals
    from django.db import close_old_connections

    signals.request_started.disconnect(close_old_connections)
    signals.request_finished.disconnect(close_old_connections)
    try:
        yield loaded, {"Authorization": f"Token {token}"}
    finally:
        signals.request_started.connect(close_old_connections)
        signals.request_finished.connect(close_old_connections)


@pytest.mark.slow  # > 10 s (--durations)
def test_the_api_has_no_server_error_and_matches_its_schema(api):
    loaded, headers = api
    failures, seen = [], []
    for result in loaded.get_all_operations():
        op = result.ok()
        seen.append(op.label)

        @given(case=op.as_strategy())
        @settings(
            max_examples=MAX_EXAMPLES,
            deadline=None,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def run(case):
            case.call_and_validate(headers=headers, checks=CHECKS)

        try:
            run()
        except BaseException as exc:  # every operation's failures (an ExceptionGroup), then all
            if isinstance(exc, KeyboardInterrupt):
                raise
            failures.append(f"{op.label}: {str(exc)[:1500]}")
    assert len(seen) > 30  # the whole API was walked
    assert not failures, "\n\n".join(failures)
