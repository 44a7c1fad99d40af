"""The interface ships in Russian: every message translated, the catalogue compiled, the pages
rendered in Russian when the user chooses it."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest
from django.urls import reverse

LOCALE = Path(__file__).resolve().parents[3] / "locale" / "ru" / "LC_MESSAGES"


def _po_entries(text: str) -> list[tuple[str, str]]:
    """(msgid, msgstr) of each entry of a .po file; plural forms joined, header included."""
    entries, cur, field = [], {}, None
    for line in [*text.splitlines(), ""]:
        line = line.strip()
        if not line:
            if "msgid" in cur:
                entries.append((cur["msgid"], cur.get("msgstr", "")))
            cur, field = {}, None
            continue
        if line.startswith("#"):
            continue
        m = re.match(r'(msgctxt|msgid_plural|msgid|msgstr(?:\[\d+\])?)\s+"(.*)"$', line)
        if m:
            field = "msgstr" if m.group(1).startswith("msgstr") else m.group(1)
            cur[field] = cur.get(field, "") + m.group(2) if field == "msgstr" else m.group(2)
        elif line.startswith('"') and field:
            cur[field] = cur.get(field, "") + line[1:-1]
    return entries


def test_every_message_has_a_russian_translation():
    entries = _po_entries((LOCALE / "django.po").read_text(encoding="utf-8"))
    untranslated = [mid for mid, mstr in entries if mid and not mstr]
    assert len(entries) > 500
    assert untranslated == []


def test_the_compiled_catalogue_holds_every_message():
    entries = _po_entries((LOCALE / "django.po").read_text(encoding="utf-8"))
    mo = (LOCALE / "django.mo").read_bytes()
    magic, _revision, count = struct.unpack("<III", mo[:12])
    assert magic == 0x950412DE  # GNU gettext .mo, little-endian
    # Header plus every translated entry: a .po edited without compilemessages fails here.
    assert count == len(entries)


@pytest.mark.django_db
def test_the_run_page_speaks_russian(world, client):
    client.force_login(world.qa)
    client.cookies["django_language"] = "ru"
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    assert '<html lang="ru">' in html
    for phrase in (
        "Погрешность в динамическом режиме",
        "СКО σ (спектральное)",
        "Спектральная плотность погрешности",
        "Корреляционная функция погрешности",
        "Исходные файлы",
    ):
        assert phrase in html, phrase
    assert "Power spectral density of the error" not in html
    # Numbers in the Russian format: a decimal comma.
    assert re.search(r'data-sigma="[0-9.e-]+">\d+,\d{3}', html)


@pytest.mark.django_db
def test_the_upload_page_speaks_russian(world, client):
    client.force_login(world.qa)
    client.cookies["django_language"] = "ru"
    html = client.get(reverse("benchruns:run_new")).content.decode()
    assert "Загрузить испытание на стенде" in html
    assert "Перетащите файл журнала сюда" in html
    assert "Проверка на сервере" in html  # the script's strings come translated too
