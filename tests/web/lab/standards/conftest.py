"""Fixtures of the reference-standard tests: the certificate tests' signing key and users."""

from tests.web.certification.conftest import (  # noqa: F401  (fixtures)
    _signing_settings,
    auditor,
    lead,
    operator,
    signing_key,
)
