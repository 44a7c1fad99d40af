"""The Digital Calibration Certificate (PTB DCC 3.3.0) of an issued certificate.

:func:`dcc_xml` builds it from the frozen record, :func:`validate_dcc` checks it against the
vendored official schemas (``dynerr_web.core.dcc``: ``schemas/``, see its README),
:func:`read_dcc` reads the stated figures back.
"""

from dynerr_web.core.dcc.schema import DCC_VERSION, dcc_schema, schema_errors

from .build import CONFORMITY, dcc_xml
from .read import DCC_UNREADABLE, DccFigures, read_dcc
from .validate import DCC_INVALID, validate_dcc

__all__ = [
    "CONFORMITY",
    "DCC_INVALID",
    "DCC_UNREADABLE",
    "DCC_VERSION",
    "DccFigures",
    "dcc_schema",
    "dcc_xml",
    "read_dcc",
    "schema_errors",
    "validate_dcc",
]
