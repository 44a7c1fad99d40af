"""Issue 17 item 9: an audit event reads in the page's language — its name ("found out of
tolerance"), its data keys (since, runs) and its coded values (no_effect) — while the stored
changes stay as written. The truth for every event name is the code that writes it: each
literal event name passed to ``audit_event``/``_audit_login``/``changes={"event": …}`` in
dynerr_web has a wording."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from django.utils import translation

from dynerr_web.certification.models import ImpactReview
from dynerr_web.core.templatetags.dynerr_ui import EVENT_KEYS, EVENT_VALUES, change_lines

ROOT = Path(__file__).resolve().parents[3] / "dynerr_web"
EVENT_NAME = re.compile(
    r'(?:audit_event\(\s*\w+,\s*|_audit_login\(\s*|"event":\s*)f?"([^"{]+)"', re.S
)


def _written_event_names() -> set[str]:
    names = set()
    for path in ROOT.rglob("*.py"):
        if "migrations" in path.parts:
            continue
        names |= set(EVENT_NAME.findall(path.read_text()))
    # f"{what} refused" with what = "signature" / "revocation" (certificates.services)
    names |= {"signature refused", "revocation refused"}
    return {n for n in names if n.strip() and not n.startswith(" ")}


def test_every_event_the_code_writes_has_a_wording():
    names = _written_event_names()
    assert {"signed", "found out of tolerance", "login failed", "download"} <= names
    assert names - set(EVENT_VALUES) == set()


def test_the_impact_review_decisions_are_worded_as_the_model_labels_them():
    for value, label in ImpactReview.Decision.choices:
        assert str(EVENT_VALUES[value]) == str(label)


@pytest.mark.parametrize(
    ("changes", "ru"),
    [
        (
            {"event": "found out of tolerance", "since": "2026-12-14", "runs": 1},
            ["событие: обнаружен выход за допуск", "с даты: 2026-12-14", "затронуто прогонов: 1"],
        ),
        (
            {"event": "impact review signed", "decision": "no_effect", "standard": "yaw-1"},
            [
                "событие: оценка последствий подписана",
                "решение: не влияет на результат",
                "эталон: yaw-1",
            ],
        ),
        (
            {"event": "signed", "meaning": "approved"},
            ["событие: подписан", "значение подписи: утверждено"],
        ),
    ],
)
def test_an_event_reads_in_russian_and_is_stored_as_written(changes, ru):
    stored = dict(changes)
    with translation.override("ru"):
        lines = change_lines(changes, model="certificates.certificate")
    assert [line for line in lines if line.split(":")[0] in {r.split(":")[0] for r in ru}] == ru
    with translation.override("en"):
        en = change_lines(changes, model="certificates.certificate")
    assert en[0] == f"event: {changes['event']}"
    assert changes == stored


def test_free_text_and_unknown_keys_stay_as_stored():
    with translation.override("ru"):
        lines = change_lines({"event": "signed", "reason": "signed by hand", "zzz": "revoked"})
    assert "zzz: revoked" in lines  # an unknown key's value is not a code: as stored
    assert any(line.endswith("signed by hand") for line in lines)
    assert set(EVENT_KEYS) >= {"event", "since", "runs", "decision", "standard"}
