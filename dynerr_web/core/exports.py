"""Helpers every CSV/XLSX export shares."""

from __future__ import annotations

__all__ = ["FORMULA_START", "spreadsheet_safe"]

# A cell starting with one of these runs as a formula in Excel, LibreOffice or Google Sheets
# (OWASP "CSV injection"): "=HYPERLINK(…)", "+cmd|…", "-2+3", "@SUM(…)", or after a tab/CR.
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(text: str) -> str:
    """`text` as a spreadsheet shows it and never evaluates: a leading apostrophe when it would
    start a formula (the apostrophe is the spreadsheet's own "this is text" mark)."""
    return "'" + text if text.startswith(FORMULA_START) else text
