"""Issue 17 item 9: the audit trail names every field of every model in the page's language.

A field whose verbose name Django derived from its attribute (``revoked_at`` → "revoked at")
was shown in English on the Russian page. The truth here is the catalogue: for every concrete
field of every dynerr model, the label the trail shows in Russian is not the English one
(except for words that are the same in both: URL, n).
"""

from __future__ import annotations

import pytest
from django.apps import apps
from django.utils import translation

from dynerr_web.core.audit import audit_label
from dynerr_web.core.templatetags.dynerr_ui import change_lines

SAME_IN_BOTH = {"URL", "n", "ID"}


def _fields():
    for model in apps.get_models():
        if not model.__module__.startswith("dynerr_web"):
            continue
        for field in model._meta.get_fields():
            if getattr(field, "concrete", False) and field.name != "id":
                yield audit_label(model), field.name


def _label(model: str, field: str, lang: str) -> str:
    with translation.override(lang):
        [line] = change_lines({field: ["a", "b"]}, model=model)
    return line.split(":", 1)[0]


def test_every_field_of_every_model_reads_in_russian_on_the_audit_trail():
    english = []
    for model, field in _fields():
        ru, en = _label(model, field, "ru"), _label(model, field, "en")
        if ru == en and en not in SAME_IN_BOTH:
            english.append(f"{model}.{field}: {en}")
    assert not english, english


@pytest.mark.parametrize(
    ("model", "field", "ru"),
    [
        ("certificates.certificate", "revoked_at", "отозван"),
        ("certificates.certificate", "revoke_reason", "причина отзыва"),
        ("benchruns.rawfile", "original_name", "исходное имя"),
    ],
)
def test_known_fields_read_as_the_lab_writes_them(model, field, ru):
    assert _label(model, field, "ru") == ru
    assert _label(model, field, "en") != ru


def test_every_model_the_trail_can_filter_on_is_named_in_russian():
    from dynerr_web.certification.views import audit_model_label

    english = []
    for model in apps.get_models():
        if not model.__module__.startswith("dynerr_web"):
            continue
        label = audit_label(model)
        with translation.override("ru"):
            ru = audit_model_label(label)
        with translation.override("en"):
            en = audit_model_label(label)
        if ru == en:
            english.append(f"{label}: {en}")
    assert not english, english
