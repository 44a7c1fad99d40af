"""Issue 11 item 14: in Russian the run and sea-trial pages show the analysis's English notes
only in a collapsed block labelled as technical notes, and the findings in Russian."""

from __future__ import annotations

import re

import pytest
from django.conf import settings
from django.urls import reverse
from django.utils.html import escape

NOTES = re.compile(r'<details class="technical-notes".*?</details>', re.S)


def _ru(client, user):
    client.force_login(user)
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    return client


@pytest.mark.django_db
def test_the_russian_run_page_keeps_english_notes_in_the_technical_block(world, client):
    html = (
        _ru(client, world.qa)
        .get(reverse("benchruns:run_detail", args=[world.run.pk]))
        .content.decode()
    )
    summary = world.run.result.summary
    notes = [str(n) for n in summary.get("notes") or []]
    assert notes, "the simulated run's analysis writes notes"
    blocks = NOTES.findall(html)
    assert len(blocks) == 1
    assert 'lang="en"' in blocks[0] and "Технические примечания" in blocks[0]
    rest = NOTES.sub("", html)
    for n in notes:
        assert escape(n) in blocks[0]
        assert escape(n) not in rest  # each English note is only inside the labelled block
    for d in summary.get("finding_details") or []:
        assert escape(d["text"]) not in rest  # findings are worded in Russian by code


@pytest.mark.django_db
def test_the_russian_sea_trial_page_labels_the_alignment_notes_as_technical(world, client):
    trial = world.trial
    html = (
        _ru(client, world.qa)
        .get(reverse("references:trial_detail", args=[trial.pk]))
        .content.decode()
    )
    notes = [str(n) for n in (trial.summary or {}).get("pair", {}).get("notes") or []]
    if not notes:
        pytest.skip("this trial's pair has no alignment notes")
    [block] = NOTES.findall(html)
    assert "Совмещение двух шкал времени: технические примечания" in block
    rest = NOTES.sub("", html)
    assert all(escape(n) in block for n in notes)
    assert not any(escape(n) in rest for n in notes)
