"""The PTB Digital Calibration Certificate (DCC 3.3.0, D-SI 2.2.1) shared by every context:
the vendored schemas (``schemas/``, see its README), a line-numbered safe XML parse and the
schema's complaints. Certification writes a DCC for each certificate it issues
(``certification.dcc``); the lab reads a reference standard's calibration DCC
(``lab.standards.dcc``)."""

from .schema import (
    DCC_NAMESPACE,
    DCC_VERSION,
    SI_NAMESPACE,
    NotXml,
    SchemaProblem,
    dcc_schema,
    parse_xml,
    schema_errors,
    schema_problems,
)

__all__ = [
    "DCC_NAMESPACE",
    "DCC_VERSION",
    "SI_NAMESPACE",
    "NotXml",
    "SchemaProblem",
    "dcc_schema",
    "parse_xml",
    "schema_errors",
    "schema_problems",
]
