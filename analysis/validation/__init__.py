"""The validation pack: published reference cases run on the lab's own installation.

ISO/IEC 17025 §7.11.2 asks that software be validated before use and after a change; EUROLAB
TR 2/2006 (§4) and GAMP 5 accept automated tests as that evidence when the lab runs them on its
own installation and keeps the report. The cases are files (``cases/*.json``, the format in
``docs/validation/reference-cases.md``): inputs, truths and tolerances a second implementation
can run too, so another lab can check its software against these.

``python -m analysis validate`` runs them (:func:`run_pack`) and prints a table or writes the
JSON report (:meth:`PackReport.to_dict`); the web's ``manage.py validate_software`` runs the
same pack and stores a signed report.
"""

from analysis.validation.cases import (
    CASE_FORMAT,
    CASES_DIR,
    Case,
    CaseFormatError,
    Check,
    load_case,
    load_cases,
)
from analysis.validation.report import (
    REPORT_FORMAT,
    CaseResult,
    CheckResult,
    PackReport,
    format_table,
    run_case,
    run_pack,
    software_identity,
)

__all__ = [
    "CASES_DIR",
    "CASE_FORMAT",
    "REPORT_FORMAT",
    "Case",
    "CaseFormatError",
    "CaseResult",
    "Check",
    "CheckResult",
    "PackReport",
    "format_table",
    "load_case",
    "load_cases",
    "run_case",
    "run_pack",
    "software_identity",
]
