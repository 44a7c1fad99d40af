"""The fonts of every PDF the site draws (certificates, QR label sheets): DejaVu Sans.

DejaVu Sans covers Cyrillic, Greek and superscripts. The fonts are registered with ReportLab
once per process from ``settings.CERT_FONT_DIR`` or from Debian's ``fonts-dejavu-core``
(``/usr/share/fonts/truetype/dejavu``); a missing font is a configuration error, said loudly.
"""

from __future__ import annotations

from pathlib import Path

from django.conf import settings
from django.core.exceptions import ImproperlyConfigured
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont

__all__ = ["FONT", "FONT_BOLD", "FONT_MONO", "register_fonts"]

FONT = "DejaVuSans"
FONT_BOLD = "DejaVuSans-Bold"
FONT_MONO = "DejaVuSansMono"
_FONT_FILES = {
    FONT: "DejaVuSans.ttf",
    FONT_BOLD: "DejaVuSans-Bold.ttf",
    FONT_MONO: "DejaVuSansMono.ttf",
}
_FONT_DIRS = (
    "/usr/share/fonts/truetype/dejavu",
    "/usr/share/fonts/dejavu",
    "/usr/local/share/fonts/dejavu",
)


def register_fonts() -> None:
    """Register :data:`FONT`, :data:`FONT_BOLD` and :data:`FONT_MONO` (once per process).

    Raises
    ------
    ImproperlyConfigured
        No folder of ``CERT_FONT_DIR`` and the Debian locations holds all three files.
    """
    if FONT in pdfmetrics.getRegisteredFontNames():
        return
    dirs = [getattr(settings, "CERT_FONT_DIR", "") or "", *_FONT_DIRS]
    for d in dirs:
        if d and all((Path(d) / f).is_file() for f in _FONT_FILES.values()):
            for name, f in _FONT_FILES.items():
                pdfmetrics.registerFont(TTFont(name, str(Path(d) / f)))
            pdfmetrics.registerFontFamily(
                FONT, normal=FONT, bold=FONT_BOLD, italic=FONT, boldItalic=FONT_BOLD
            )
            return
    raise ImproperlyConfigured(
        "DejaVu Sans fonts (with Cyrillic) are needed for certificates: install Debian's "
        "fonts-dejavu-core or set CERT_FONT_DIR to a folder holding "
        + ", ".join(_FONT_FILES.values())
    )
